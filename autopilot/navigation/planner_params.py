"""The planner's parameters, apart from the planner so that the parameter registry (read at
every vehicle start) does not import scipy.interpolate and scipy.sparse with it (~0.9 s)."""

from __future__ import annotations

from autopilot.params.registry import ParamDef

PARAMS: tuple[ParamDef, ...] = (
    ParamDef("PLN_MARGIN_M", 5.0, 0.0, 200.0, "m",
             "Planned routes keep this far from no-fly zones and obstacles, plus PLN_EPH_K x eph"),
    ParamDef("PLN_EPH_K", 2.0, 0.0, 20.0, "",
             "Extra route clearance per metre of horizontal position uncertainty (eph)"),
    ParamDef("PLN_REROUTE", 0, 0, 1, "",
             "Mission leg through an exclusion zone: 0 refuse the mission, 1 fly a planned detour",
             True),
    ParamDef("PLN_GNSS_W", 1.0, 0.0, 50.0, "",
             "Route cost weight of predicted HDOP above PLN_HDOP_OK (0: shortest route)"),
    ParamDef("PLN_HDOP_OK", 1.5, 0.5, 10.0, "",
             "Predicted HDOP up to which a route pays no GNSS cost"),
)  # fmt: skip

"""MAVSDK's failure plugin (native binding) injects GPS OFF into the real vehicle process.

The plugin reads SYS_FAILURE_EN when it is created and refuses locally (DISABLED) while
it is 0, so the parameter is set first; then INJECT_FAILURE gps/off must succeed and the
GPS info MAVSDK shows must go to no fix, an unsimulated unit must come back UNSUPPORTED,
and gps/ok must bring the 3D fix back.
"""

from __future__ import annotations

from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.failure import FailureAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.failure import FailureError, FailureResult, FailureType, FailureUnit
from mavsdk.plugins.telemetry import FixType

from tests.integration import mavsdk_scenarios as sc
from tests.integration.vehicle_process import VehicleProcess

pytestmark = pytest.mark.integration


async def _fix_type_becomes(telemetry: TelemetryAsync, want: Any) -> None:
    async for info in telemetry.subscribe_gps_info():
        if info.fix_type == want:
            return


async def _gps_off_then_ok(vehicle: VehicleProcess) -> None:
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await m.add_any_connection(f"udpin://0.0.0.0:{vehicle.client_port}")
        system = await m.first_autopilot(timeout_s=5.0)
        assert system is not None
        param = ParamAsync(system)
        telemetry = TelemetryAsync(system)
        await param.set_param_int("SYS_FAILURE_EN", 1)
        failure = FailureAsync(system)
        try:
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
            await _fix_type_becomes(telemetry, FixType.NO_FIX)
            with pytest.raises(FailureError) as err:
                await failure.inject(FailureUnit.SENSOR_OPTICAL_FLOW, FailureType.OFF, 0)
            assert err.value.result == FailureResult.UNSUPPORTED
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
            await _fix_type_becomes(telemetry, FixType.FIX_3D)
        finally:
            await param.set_param_int("SYS_FAILURE_EN", 0)
            for plugin in (failure, telemetry, param):
                plugin.destroy()
    finally:
        m.destroy()


@pytest.mark.timeout(60)
def test_mavsdk_failure_plugin_turns_gps_off_and_on(module_vehicle: VehicleProcess) -> None:
    try:
        sc.run(_gps_off_then_ok(module_vehicle), 50)
    except BaseException as exc:
        exc.add_note(f"vehicle console (tail):\n{module_vehicle.console()}")
        raise

"""Memory stays flat: the real process at ``--speedup max`` with a pymavlink client
attached and a log directory, RSS sampled every 20 sim s for ~25 wall s.

Before the logs were streamed the RSS grew 3.3-4.2 MiB per sim-minute (the flight log's
rows as tuples: 50 rows/s x 40 floats); the bound below fails that by a factor of 3 and
leaves allocator noise (flat runs measure within +-0.05 MiB/sim-min) a wide margin.
``hexsitl bench soak --sim-s 3600`` is the full hour.
"""

from __future__ import annotations

from pathlib import Path

from autopilot.tools.bench_soak import WARMUP_S, soak

MAX_SLOPE_MB_PER_MIN = 1.0
WALL_S = 25.0
SAMPLE_S = 20.0
MIN_SAMPLES = 3  # after the warm-up minute: even a host at 10x gives 125 s / 20 s = 9


def test_rss_stays_flat_with_a_client_attached(tmp_path: Path) -> None:
    res = soak(3600.0, tmp_path, sample_period_s=SAMPLE_S, max_wall_s=WALL_S)
    series = ", ".join(f"{t:.0f}s {r:.1f}" for t, r in zip(res.sim_s, res.rss_mb, strict=True))
    print(f"RSS MiB: {series}; slope {res.slope_mb_per_min:+.3f} MiB/sim-min")
    assert sum(t >= WARMUP_S for t in res.sim_s) >= MIN_SAMPLES, series
    assert res.frames > 1000  # the client was really attached and fed
    assert res.slope_mb_per_min < MAX_SLOPE_MB_PER_MIN, series

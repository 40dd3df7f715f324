"""The sensing arrays one realistic flight keeps between chunks: the sensors' own state,
the filter, the output predictor, the sample ring and the random stream.

``SensingState.start`` sets them for a vehicle at a known state (the filter starts there
with its initial spreads, as after an EKF origin is set); ``normals`` hands the flight
kernel the standard normals of the next periods, keeping those a chunk did not use for
the next one, so a flight flown in chunks is the flight flown in one.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from autopilot.estimation.ekf import D_SIZE, X_GBIAS, X_SIZE, ekf_init
from autopilot.estimation.ekf_params import EkfParams, matched_ekf_params, pack_ekf_params
from autopilot.estimation.output_predictor import NAV_SIZE
from autopilot.flight.sensed_loop import (
    COUNTERS_SIZE,
    K_GPS_EVERY,
    K_LAG,
    K_LAST_GPS,
    K_STEP,
    PREV_SIZE,
)
from sim.sensor_models import (
    NORMALS_PER_STEP,
    SAMPLE_GPS_POS,
    SAMPLE_GPS_VALID,
    SAMPLE_GPS_VEL,
    SAMPLE_GYRO,
    SAMPLE_SIZE,
    earth_field_ned,
    initial_sensor_state,
)
from sim.sensor_params import (
    S_GPS_LAG,
    S_GPS_RATE,
    SensorParams,
    gps_lag_periods,
    gps_period_steps,
    pack_sensor_params,
)

SLOWEST_GPS_HZ = 1.0
"""The slowest GPS rate a flight may switch to (SIM_GPS1_HZ's floor), Hz."""
NORMALS_BLOCK = 256
"""Periods of sensor noise drawn from the generator in one call (``normals``)."""


@dataclass
class SensingState:
    """Everything ``sensed_loop.run_sensed_loop`` reads and advances (module docstring)."""

    sensors: SensorParams
    filter: EkfParams
    rng: np.random.Generator
    dt_s: float
    sp: np.ndarray = field(init=False)
    ep: np.ndarray = field(init=False)
    earth: np.ndarray = field(init=False)
    sstate: np.ndarray = field(init=False)
    samples: np.ndarray = field(init=False)
    ekf_x: np.ndarray = field(init=False)
    ekf_P: np.ndarray = field(init=False)
    nav: np.ndarray = field(init=False)
    nav_ring: np.ndarray = field(init=False)
    prev: np.ndarray = field(init=False)
    counters: np.ndarray = field(init=False)
    ratios: np.ndarray = field(init=False)
    fused: np.ndarray = field(init=False)
    drawn: np.ndarray = field(init=False)
    drawn_at: int = field(init=False)

    @classmethod
    def create(cls, sensors: SensorParams, rng: np.random.Generator, dt_s: float,
               filter_params: EkfParams | None = None) -> SensingState:
        """Sensing for ``sensors`` (validated), the filter matched to them by default."""
        sensors.check()
        return cls(sensors, filter_params or matched_ekf_params(sensors), rng, dt_s)

    def __post_init__(self) -> None:
        self.sp = pack_sensor_params(self.sensors)
        self.ep = pack_ekf_params(self.filter)
        self.earth = np.array(earth_field_ned(self.sp))
        lag = gps_lag_periods(self.sensors, self.dt_s)
        self.samples = np.zeros((self.ring_rows(lag), SAMPLE_SIZE))
        self.nav_ring = np.zeros((lag, NAV_SIZE))
        self.ekf_x = np.zeros(X_SIZE)
        self.ekf_P = np.zeros((D_SIZE, D_SIZE))
        self.nav = np.zeros(NAV_SIZE)
        self.prev = np.zeros(PREV_SIZE)
        self.counters = np.zeros(COUNTERS_SIZE, dtype=np.int64)
        self.counters[K_GPS_EVERY] = gps_period_steps(self.sensors, self.dt_s)
        self.counters[K_LAG] = lag
        self.ratios = np.zeros(4)
        self.fused = np.zeros(3, dtype=np.int64)
        self.sstate = initial_sensor_state(self.sp, self.rng)
        self.drawn = np.zeros((0, NORMALS_PER_STEP))
        self.drawn_at = 0

    def start(self, pos: np.ndarray, vel: np.ndarray, q: np.ndarray) -> None:
        """The filter and the output predictor at this true state, the rings cleared;
        the sensors keep their turn-on biases."""
        ekf_init(self.ekf_x, self.ekf_P, np.asarray(pos, float), np.asarray(vel, float),
                 np.asarray(q, float), self.ep)
        self.nav[:] = self.ekf_x[:NAV_SIZE]
        self.nav_ring[:] = self.nav
        self.samples[:] = 0.0
        self.prev[0:4] = q
        self.prev[4:7] = vel
        self.counters[K_STEP] = 0
        self.counters[K_LAST_GPS] = 0
        self.ratios[:] = 0.0
        self.fused[:] = 0

    def ring_rows(self, lag: int) -> int:
        """Rows of the sample ring: the ``lag`` periods the filter runs behind, the period
        it processes, and one period of the slowest GPS (``SLOWEST_GPS_HZ``) before it,
        so the newest fix the filter has received is still there (``latest_fix``)."""
        slowest = replace(self.sensors, gps_rate_hz=min(SLOWEST_GPS_HZ, self.sensors.gps_rate_hz))
        return lag + 1 + gps_period_steps(slowest, self.dt_s)

    def set_gps_rate(self, rate_hz: float) -> None:
        """Fixes every ``1 / rate_hz`` s from the next period on (ValueError if not
        >= ``SLOWEST_GPS_HZ`` or the sensors' own rate, whichever is lower)."""
        if not rate_hz >= min(SLOWEST_GPS_HZ, self.sensors.gps_rate_hz):
            raise ValueError(f"GPS rate must be >= {SLOWEST_GPS_HZ:g} Hz, got {rate_hz}")
        self.sp[S_GPS_RATE] = rate_hz
        self.counters[K_GPS_EVERY] = gps_period_steps(
            replace(self.sensors, gps_rate_hz=rate_hz), self.dt_s)

    def set_gps_lag(self, lag_s: float) -> bool:
        """A new GPS lag, which sizes the sample ring the filter runs behind by: True if
        it took effect (no period flown since ``start``, as at start-up), False if the
        flight has begun (the lag is then kept).  ValueError if negative."""
        if not lag_s >= 0:
            raise ValueError(f"GPS lag must be >= 0 s, got {lag_s}")
        if self.counters[K_STEP] != 0:
            return False
        lag = gps_lag_periods(replace(self.sensors, gps_lag_s=lag_s), self.dt_s)
        self.sp[S_GPS_LAG] = lag_s
        self.samples = np.zeros((self.ring_rows(lag), SAMPLE_SIZE))
        self.nav_ring = np.zeros((lag, NAV_SIZE))
        self.nav_ring[:] = self.nav
        self.counters[K_LAG] = lag
        return True

    def normals(self, n: int) -> np.ndarray:
        """(n, NORMALS_PER_STEP) draws for the next ``n`` periods, the ones put back by
        ``keep_unused`` first.  The generator is drawn from ``NORMALS_BLOCK`` periods at a
        time: numpy's Generator fills an array in order, so the draws are those of one
        call per chunk, only fewer calls."""
        have = self.drawn.shape[0] - self.drawn_at
        if have < n:
            fresh = self.rng.standard_normal((max(n - have, NORMALS_BLOCK), NORMALS_PER_STEP))
            self.drawn = np.vstack((self.drawn[self.drawn_at:], fresh)) if have else fresh
            self.drawn_at = 0
        out = self.drawn[self.drawn_at:self.drawn_at + n]
        self.drawn_at += n
        return out

    def keep_unused(self, normals: np.ndarray, used: int) -> None:
        """Put back the draws of the periods a chunk did not fly (``normals`` the block the
        last ``normals`` call returned)."""
        self.drawn_at -= normals.shape[0] - used

    def gps_age_s(self) -> float:
        """Seconds of the filter's time since it last fused a GPS fix."""
        c = self.counters.tolist()   # plain ints: this is called many times a second
        return max(0.0, (c[K_STEP] - c[K_LAG] - c[K_LAST_GPS]) * self.dt_s)

    def latest_fix(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(position NED m, velocity NED m/s) of the newest fix the filter has received
        (taken ``gps_lag_s`` ago), or None if none came in the last GPS period."""
        k = int(self.counters[K_STEP]) - int(self.counters[K_LAG]) - 1
        ring = self.samples.shape[0]
        for j in range(k, max(-1, k - int(self.counters[K_GPS_EVERY])), -1):
            row = self.samples[j % ring]
            if row[SAMPLE_GPS_VALID] > 0.5:
                return (row[SAMPLE_GPS_POS:SAMPLE_GPS_POS + 3].copy(),
                        row[SAMPLE_GPS_VEL:SAMPLE_GPS_VEL + 3].copy())
        return None

    def latest_sample(self) -> np.ndarray:
        """The newest sample row (zeros before the first period)."""
        k = int(self.counters[K_STEP])
        return self.samples[(k - 1) % self.samples.shape[0]].copy() if k else \
            np.zeros(self.samples.shape[1])

    def true_specific_force(self) -> tuple[float, float, float]:
        """The true specific force of the newest period (m/s/s, body FRD), what its
        accelerometer sample measures before bias and noise."""
        return float(self.prev[7]), float(self.prev[8]), float(self.prev[9])

    def body_rates(self) -> tuple[float, float, float]:
        """The newest gyro sample less the filter's bias (rad/s)."""
        k = int(self.counters[K_STEP])
        if k == 0:
            return 0.0, 0.0, 0.0
        g = self.samples[(k - 1) % self.samples.shape[0], SAMPLE_GYRO:SAMPLE_GYRO + 3]
        b = self.ekf_x[X_GBIAS:X_GBIAS + 3]
        return float(g[0] - b[0]), float(g[1] - b[1]), float(g[2] - b[2])

    def estimate(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The output predictor's (position NED m, velocity NED m/s, quaternion) now."""
        return self.nav[0:3].copy(), self.nav[3:6].copy(), self.nav[6:10].copy()

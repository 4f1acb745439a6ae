"""Seeded disturbances: soil fields, the exogenous tape, the sensor-fault tapes.

Everything here is drawn from the seed alone and never from the controls, so
two controllers run from the same seed meet the same soil, tide, weather,
engine setpoint, debris and sensor faults, second for second. Tapes are made
in chunks of :data:`TAPE_CHUNK_S` seconds, each from ``(seed, key, chunk)``
with the processes' states carried across chunk boundaries: the first hour of
a 12 h run is the same as a 1 h run.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

from pplc.plant.instruments import CHANNELS, EXO_COLUMNS, EXO_INDEX, EXO_PROCS, KIND_ANALOG
from pplc.plant.params import (
    KEY_EXOGENOUS,
    KEY_SENSORS,
    KEY_SOIL,
    TAPE_CHUNK_S,
    PlantParams,
)
from pplc.plant.physics import FIELD_ENERGY, FIELD_LAYER, FIELD_PROFILE, X

DAY_S = 86400.0
HOUR_S = 3600.0


def rng_for(seed: int, key: int, *more: int) -> np.random.Generator:
    """Independent generator for one purpose of one seed."""
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return np.random.default_rng(np.random.SeedSequence([int(seed), key, *more]))


# ------------------------------------------------------------------- soil
def soil_fields(params: PlantParams, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random-Fourier modes (3, M, 3) and clay lenses (L, 5) of the soil at this seed.

    modes[f, j] = (k_θ per deg, k_x per m, phase) for f in layer, energy,
    profile; lenses[j] = (θ_c deg, x_c m, r_θ deg, r_x m, unused).
    """
    so, sw, la = params.soil, params.vessel.swing, params.vessel.ladder
    rng = rng_for(seed, KEY_SOIL)
    m = so.field_modes
    modes = np.zeros((3, m, 3))
    for f in (FIELD_LAYER, FIELD_ENERGY):
        modes[f, :, 0] = rng.normal(0.0, 1.0 / so.angle_correlation_deg, m)
        modes[f, :, 1] = rng.normal(0.0, 1.0 / so.advance_correlation_m, m)
        modes[f, :, 2] = rng.uniform(0.0, 2.0 * math.pi, m)
    modes[FIELD_PROFILE, :, 1] = rng.normal(0.0, 1.0 / la.profile_length_m, m)
    modes[FIELD_PROFILE, :, 2] = rng.uniform(0.0, 2.0 * math.pi, m)
    n_lens = int(rng.poisson(so.lenses_per_100m * so.field_length_m / 100.0))
    lenses = np.zeros((max(n_lens, 1), 5))
    if n_lens:
        lenses[:, 0] = rng.uniform(-sw.arc_half_angle_deg, sw.arc_half_angle_deg, n_lens)
        lenses[:, 1] = rng.uniform(0.0, so.field_length_m, n_lens)
        spread = so.lens_size_spread
        lenses[:, 2] = so.lens_width_deg * rng.uniform(1.0 - spread, 1.0 + spread, n_lens)
        lenses[:, 3] = so.lens_length_m * rng.uniform(1.0 - spread, 1.0 + spread, n_lens)
    else:  # a dummy far away with no weight
        lenses[0] = (0.0, 0.0, 1e-6, 1e-6, 0.0)
        lenses[0, 0] = 1e9
    return modes, lenses


# -------------------------------------------------------------- processes
def _ou(rng, n, mean, std, tau_s, prev):
    """Ornstein-Uhlenbeck wander (1 s samples), continuing from ``prev`` (deviation)."""
    a = math.exp(-1.0 / tau_s)
    b = std * math.sqrt(1.0 - a * a)
    e = rng.standard_normal(n)
    dev, _ = lfilter([b], [1.0, -a], e, zi=np.array([a * prev]))
    return mean + dev, float(dev[-1])


def _saw(t, low, high, fall_per_h, rise_per_h, phase):
    """Triangle wave: falls at fall_per_h, refills at rise_per_h between low and high."""
    span = high - low
    t_fall = span / fall_per_h * HOUR_S
    t_rise = span / rise_per_h * HOUR_S
    period = t_fall + t_rise
    u = (t + phase * period) % period
    return np.where(u < t_fall, high - span * u / t_fall, low + span * (u - t_fall) / t_rise)


class Disturbances:
    """All seeded inputs of one run: soil fields and the tapes, chunk by chunk.

    ``row(t)`` gives, for second ``t``: the exogenous row (``EXO_COLUMNS``),
    the white-noise row (one N(0,1) per channel), and the spike, dropout and
    stuck rows of the sensor faults.
    """

    def __init__(self, params: PlantParams, seed: int, chunk_s: int = TAPE_CHUNK_S):
        self.params = params
        self.seed = int(seed)
        self.chunk_s = int(chunk_s)
        self.modes, self.lenses = soil_fields(params, seed)
        rng0 = rng_for(seed, KEY_EXOGENOUS, 0)
        self._phase = {name: rng0.uniform(0.0, 1.0) for name in EXO_COLUMNS}
        self._tide_phase = rng0.uniform(0.0, 2.0 * math.pi)
        self._tide_phase2 = rng0.uniform(0.0, 2.0 * math.pi)
        self._carry_exo: dict = {}
        self._carry_faults: list[tuple[int, int, str]] = []  # (channel, remaining s, "drop"|"stuck")
        self._chunks: dict[int, tuple] = {}
        self._carry_at: dict[int, tuple] = {}
        self._next_chunk = 0
        self.cache_chunks = 3
        self.n_channels = len(CHANNELS)
        self._analog = np.array([i for i, c in enumerate(CHANNELS) if c.kind == KIND_ANALOG])
        self.fault_counts = {"dropouts": 0, "spikes": 0, "stuck": 0}

    # -- access
    def chunk(self, i: int) -> tuple:
        """(exo, noise, spike, drop, stuck) arrays of chunk ``i``.

        Chunks are made in order; the carried process states at each chunk start
        are kept, so a chunk dropped from the small cache is made again exactly.
        """
        if i in self._chunks:
            return self._chunks[i]
        while self._next_chunk <= i:
            k = self._next_chunk
            self._carry_at[k] = (dict(self._carry_exo), list(self._carry_faults), dict(self.fault_counts))
            self._store(k, self._make_chunk(k))
            self._next_chunk += 1
        if i not in self._chunks:  # an older chunk: make it again from its carried state
            saved = (self._carry_exo, self._carry_faults, self.fault_counts)
            exo_c, faults_c, counts = self._carry_at[i]
            self._carry_exo, self._carry_faults, self.fault_counts = dict(exo_c), list(faults_c), dict(counts)
            self._store(i, self._make_chunk(i))
            self._carry_exo, self._carry_faults, self.fault_counts = saved
        return self._chunks[i]

    def _store(self, k: int, chunk: tuple) -> None:
        self._chunks[k] = chunk
        while len(self._chunks) > self.cache_chunks:
            del self._chunks[max(self._chunks, key=lambda j: abs(j - k))]

    def rows(self, t: int) -> tuple:
        c, r = divmod(int(t), self.chunk_s)
        exo, noise, spike, drop, stuck = self.chunk(c)
        return exo[r], noise[r], spike[r], drop[r], stuck[r]

    # -- generation
    def _value(self, v):
        if isinstance(v, str) and v.startswith("env."):
            return float(getattr(self.params.environment, v[4:]))
        return float(v)

    def tide_m(self, t: np.ndarray) -> np.ndarray:
        """Semi-diurnal tide with a small quarter-diurnal overtide (m above datum)."""
        env = self.params.environment
        w = 2.0 * math.pi / (env.tide_period_h * HOUR_S)
        return env.tide_amplitude_m * (
            np.cos(w * t + self._tide_phase)
            + env.tide_overtide_ratio * np.cos(2.0 * w * t + self._tide_phase2)
        )

    def _make_chunk(self, k: int) -> tuple:
        n = self.chunk_s
        t = k * n + np.arange(n, dtype=float)
        rng = rng_for(self.seed, KEY_EXOGENOUS, 1, k)
        exo = np.zeros((n, len(EXO_COLUMNS)))
        self._drivers(exo, t, rng)
        for name, proc in EXO_PROCS:
            exo[:, EXO_INDEX[name]] = self._process(name, proc, exo, t, rng)
        faults = self._faults(k, rng_for(self.seed, KEY_SENSORS, 1, k))
        return (exo, *faults)

    def _drivers(self, exo, t, rng):
        env, so, mp = self.params.environment, self.params.soil, self.params.vessel.main_pump
        n = len(t)
        c = self._carry_exo
        exo[:, X.TIDE_M] = self.tide_m(t)
        # main-engine speed setpoint: rare steps (the engineer's hand), at or below rated
        level = c.get("eng", 0.0)
        steps = np.zeros(n)
        for _ in range(rng.poisson(env.engine_setpoint_changes_per_hour * n / HOUR_S)):
            steps[rng.integers(n)] += rng.normal(0.0, env.engine_setpoint_step_pct / 100.0)
        lim = env.engine_setpoint_range_pct / 100.0
        rel = np.empty(n)
        for i in range(n):  # bounded cumulative sum: never above the rated speed
            if steps[i]:
                level = min(max(level + steps[i], -lim), 0.0)
            rel[i] = level
        c["eng"] = level
        exo[:, X.ENGINE_SETPOINT_RPM] = np.round(mp.engine_speed_rpm * (1.0 + rel))
        daily = np.cos(2.0 * math.pi * (t / DAY_S - env.air_temp_peak_hour / 24.0))
        ou, c["air"] = _ou(
            rng, n, 0.0, env.air_temp_wander_degc, env.air_temp_wander_time_s, c.get("air", 0.0)
        )
        exo[:, X.AIR_TEMP_DEGC] = env.air_temp_mean_degc + env.air_temp_daily_degc * daily + ou
        ou, c["water"] = _ou(
            rng, n, 0.0, env.water_temp_wander_degc, env.water_temp_wander_time_s, c.get("water", 0.0)
        )
        exo[:, X.WATER_TEMP_DEGC] = (
            env.water_temp_degc + env.water_temp_daily_share * env.air_temp_daily_degc * daily + ou
        )
        exo[:, X.RIPPLE] = rng.standard_normal(n)
        # debris clogging the suction mouth: Poisson events decaying exponentially
        imp = np.zeros(n)
        for _ in range(rng.poisson(so.debris_per_hour * n / HOUR_S)):
            at = rng.integers(n)
            if rng.random() < so.debris_large_share:
                imp[at] += so.debris_large_inlet_loss * rng.uniform(
                    1.0 - so.debris_large_spread, 1.0 + so.debris_large_spread
                )
            else:
                imp[at] += rng.exponential(so.debris_inlet_loss)
        a = math.exp(-1.0 / so.debris_decay_s)
        deb, _ = lfilter([1.0], [1.0, -a], imp, zi=np.array([a * c.get("debris", 0.0)]))
        c["debris"] = float(deb[-1])
        exo[:, X.DEBRIS_LOSS] = deb
        vib, c["vib"] = _ou(rng, n, 0.0, 1.0, self.params.sensors.vibration_time_s, c.get("vib", 0.0))
        exo[:, X.VIBRATION] = vib

    def _process(self, name, proc, exo, t, rng):
        n = len(t)
        c = self._carry_exo
        out = np.zeros(n)
        for j, comp in enumerate(proc):
            kind = comp[0]
            key = f"{name}:{j}"
            if kind == "const":
                out += self._value(comp[1])
            elif kind == "ou":
                mean, std, tau = (self._value(v) for v in comp[1:])
                x, c[key] = _ou(rng, n, mean, std, tau, c.get(key, 0.0))
                out += x
            elif kind == "cycle":
                amp, period = self._value(comp[1]), self._value(comp[2])
                out += amp * np.sin(2.0 * math.pi * (t / period + self._phase[name]))
            elif kind == "daily":
                amp, peak = self._value(comp[1]), self._value(comp[2])
                out += amp * np.cos(2.0 * math.pi * (t / DAY_S - peak / 24.0))
            elif kind == "drift":
                out += self._value(comp[1]) * t / HOUR_S
            elif kind == "saw":
                low, high, fall, rise = (self._value(v) for v in comp[1:])
                out += _saw(t, low, high, fall, rise, self._phase[name])
            elif kind == "steps":
                std, rate, low, high = (self._value(v) for v in comp[1:])
                level = c.get(key, 0.0)
                jumps = np.zeros(n)
                for _ in range(rng.poisson(rate * n / HOUR_S)):
                    jumps[rng.integers(n)] += rng.normal(0.0, std)
                lv = np.empty(n)
                for i in range(n):
                    if jumps[i]:
                        level = min(max(level + jumps[i], low), high)
                    lv[i] = level
                c[key] = level
                out += lv
            elif kind == "ref":
                out += self._value(comp[2]) * exo[:, EXO_INDEX[comp[1]]]
            elif kind == "absref":
                out += self._value(comp[2]) * np.abs(exo[:, EXO_INDEX[comp[1]]])
            elif kind == "tide_rate":
                rate = np.gradient(self.tide_m(t)) if n > 1 else np.zeros(n)
                w = 2.0 * math.pi / (self.params.environment.tide_period_h * HOUR_S)
                amp = max(self.params.environment.tide_amplitude_m, 1e-9)
                out += self._value(comp[1]) * np.abs(rate) / (w * amp)
            elif kind == "tide_flip":
                rate = np.gradient(self.tide_m(t)) if n > 1 else np.zeros(n)
                out += np.where(rate < 0.0, self._value(comp[1]), 0.0)
            elif kind == "clip":
                out = np.clip(out, self._value(comp[1]), self._value(comp[2]))
            elif kind == "wrap":
                out = np.mod(out, self._value(comp[1]))
            else:  # pragma: no cover - table error
                raise ValueError(f"unknown process component {kind!r} of {name}")
        return out

    def _faults(self, k, rng):
        """White noise and the fault tapes of one chunk (faults may run into the next chunk)."""
        n, nch = self.chunk_s, self.n_channels
        sen = self.params.sensors
        noise = rng.standard_normal((n, nch), dtype=np.float32)
        spike = np.zeros((n, nch), np.float32)
        drop = np.zeros((n, nch), bool)
        stuck = np.zeros((n, nch), bool)
        hours = n / HOUR_S
        carry, self._carry_faults = self._carry_faults, []

        def mark(mask, ch, start, length, what):
            end = start + length
            mask[start : min(end, n), ch] = True
            if end > n:
                self._carry_faults.append((ch, end - n, what))

        for ch, remaining, what in carry:
            mark(drop if what == "drop" else stuck, ch, 0, remaining, what)
        # dropouts on any channel
        for _ in range(rng.poisson(sen.dropouts_per_channel_hour * nch * hours)):
            ch = int(rng.integers(nch))
            length = int(rng.integers(sen.dropout_min_s, max(sen.dropout_max_s, sen.dropout_min_s) + 1))
            mark(drop, ch, int(rng.integers(n)), length, "drop")
            self.fault_counts["dropouts"] += 1
        # spikes and stuck sensors on analog channels
        na = len(self._analog)
        for _ in range(rng.poisson(sen.spikes_per_channel_hour * na * hours)):
            ch = int(self._analog[rng.integers(na)])
            size = rng.uniform(sen.spike_min_span, max(sen.spike_max_span, sen.spike_min_span))
            spike[int(rng.integers(n)), ch] = size * (1.0 if rng.random() < 0.5 else -1.0)
            self.fault_counts["spikes"] += 1
        for _ in range(rng.poisson(sen.stuck_per_hour * hours)):
            ch = int(self._analog[rng.integers(na)])
            length = int(rng.integers(sen.stuck_min_s, max(sen.stuck_max_s, sen.stuck_min_s) + 1))
            mark(stuck, ch, int(rng.integers(n)), length, "stuck")
            self.fault_counts["stuck"] += 1
        return noise, spike, drop, stuck

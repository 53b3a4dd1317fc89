"""Displacement protocols: the Eq. (19) sinusoid and user-sampled histories.

A protocol is a value: it yields time t [s], displacement x [m] (the spring extension in tension,
the tip displacement x_e in bending) and its rate dx/dt [m/s], all read-only arrays of one length.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

from .parameters import Quantity

__all__ = ["MAX_SAMPLES", "Protocol", "SampledProtocol",
           "SinusoidProtocol", "check_sample_budget"]

# The most samples one run may have. A run holds about 110 bytes per sample (time, displacement,
# rate, and per run the scale force, state, slip indicator and slider offset, plus the shared
# spring and module forces), so this is about 0.45 GB: cycles and steps per cycle are each
# bounded, but their product is what allocates. The explorer uses a smaller budget of its own
# (``scalejam serve --max-samples``, app/limits.py's DEFAULT_MAX_SAMPLES).
MAX_SAMPLES = 4_000_000


def check_sample_budget(n_samples: int, budget: int, *, cycles: int | None = None,
                        steps_per_cycle: int | None = None) -> None:
    """Refuse a run of ``n_samples`` samples above ``budget``, before anything is allocated."""
    if n_samples <= budget:
        return
    what = (f"cycles x steps_per_cycle + 1 = {cycles} x {steps_per_cycle} + 1 = "
            f"{n_samples:,} samples" if cycles is not None else f"{n_samples:,} samples")
    raise ValueError(
        f"protocol: {what} exceeds the budget of {budget:,} samples per run; "
        f"lower cycles or steps_per_cycle so that their product is at most {budget - 1:,}"
    )

_AMPLITUDE = Quantity(
    symbol="a", description="half the stroke of the Eq. (19) sinusoid", unit="m",
    short="amplitude",
    source="Section 3: a = 10 mm (tension), 7.5 mm (straight bending), 5 mm (bent)",
    lo=-0.5, hi=0.5, display_unit="mm", scale=1e-3, step=0.1, ui=(0.5, 20.0))
_PERIOD = Quantity(
    symbol="t_f", description="cycle time", unit="s",
    source="Table 1: 't_f: Simulation and Experiment cycle time, 120 [s]'",
    lo=0.0, hi=1e6, lo_open=True, step=1.0, ui=(10.0, 300.0))
_CYCLES = Quantity(
    symbol="n_cyc", description="number of cycles", unit="", short="cycles",
    source="assumption: one cycle, as in the paper's figures", lo=1, hi=1000, step=1)
_STEPS = Quantity(
    symbol="N", description="time steps per cycle", unit="", short="steps per cycle",
    source="assumption: 2,000 steps per cycle converge peak force and loop energy to 0.5%",
    lo=8, hi=1_000_000, step=100, ui=(200.0, 20000.0))

PROTOCOL_QUANTITIES: dict[str, Quantity] = {
    "amplitude": _AMPLITUDE,
    "period": _PERIOD,
    "cycles": _CYCLES,
    "steps_per_cycle": _STEPS,
}


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class SinusoidProtocol:
    """Eq. (19): x(t) = a (sin(2 pi t / t_f - pi/2) + 1), repeated ``cycles`` times.

    Sampled at ``steps_per_cycle`` equal steps per cycle, both ends included, so a cycle of
    N steps has N + 1 samples and ends where it started.
    """

    amplitude: float  # a [m]
    period: float = 120.0  # t_f [s]
    cycles: int = 1
    steps_per_cycle: int = 2000

    def __post_init__(self) -> None:
        for name in ("amplitude", "period"):
            v = PROTOCOL_QUANTITIES[name].check(f"protocol.{name}", getattr(self, name))
            object.__setattr__(self, name, v)
        for name in ("cycles", "steps_per_cycle"):
            value = getattr(self, name)
            v = PROTOCOL_QUANTITIES[name].check(f"protocol.{name}", value)
            if v != int(v):
                raise ValueError(f"protocol.{name} = {value!r} must be a whole number")
            object.__setattr__(self, name, int(v))
        check_sample_budget(self.n_samples, MAX_SAMPLES, cycles=self.cycles,
                            steps_per_cycle=self.steps_per_cycle)

    @property
    def n_samples(self) -> int:
        return self.cycles * self.steps_per_cycle + 1

    @cached_property
    def t(self) -> np.ndarray:
        """Time [s]."""
        return _readonly(np.linspace(0.0, self.cycles * self.period, self.n_samples))

    @cached_property
    def x(self) -> np.ndarray:
        """Displacement [m]; exactly 0 at the start and end of every cycle."""
        k = np.arange(self.n_samples) % self.steps_per_cycle
        phase = 2.0 * np.pi * k / self.steps_per_cycle
        # a (sin(phase - pi/2) + 1) = a (1 - cos(phase)); written so the cycle ends at exactly 0.
        return _readonly(self.amplitude * (1.0 - np.cos(phase)))

    @cached_property
    def xdot(self) -> np.ndarray:
        """Displacement rate [m/s], the analytic derivative of Eq. (19)."""
        k = np.arange(self.n_samples) % self.steps_per_cycle
        phase = 2.0 * np.pi * k / self.steps_per_cycle
        return _readonly(self.amplitude * (2.0 * np.pi / self.period) * np.sin(phase))

    @cached_property
    def turn_index(self) -> int:
        """Index of the first extreme displacement: the end of the first loading branch."""
        return int(np.argmax(np.abs(self.x)))


@dataclass(frozen=True, eq=False)
class SampledProtocol:
    """Any displacement history: strictly increasing times [s] and displacements [m].

    The rate is taken by second-order finite differences (``numpy.gradient``).
    """

    times: np.ndarray = field(repr=False)
    displacements: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("times", "displacements"):
            raw = getattr(self, name)
            try:
                a = np.asarray(raw, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"protocol.{name} must be a 1-D sequence of numbers") from None
            if a.ndim != 1 or np.asarray(raw).dtype.kind not in "iuf":
                shape = "x".join(map(str, a.shape)) or "scalar"
                raise ValueError(f"protocol.{name} must be a 1-D array of real numbers; got "
                                 f"{shape} of {np.asarray(raw).dtype}")
            arrays[name] = a
        t, x = arrays["times"], arrays["displacements"]
        check_sample_budget(t.size, MAX_SAMPLES)
        if t.size < 2:
            raise ValueError(f"protocol.times has {t.size} samples; at least 2 are needed")
        if x.size != t.size:
            raise ValueError(
                f"protocol.displacements has {x.size} samples but protocol.times has {t.size}"
            )
        for name, a in (("times", t), ("displacements", x)):
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise ValueError(
                    f"protocol.{name}[{bad[0]}] = {a[bad[0]]} is not finite; all samples must be"
                )
        dt = np.diff(t)
        if np.any(dt <= 0.0):
            i = int(np.flatnonzero(dt <= 0.0)[0])
            raise ValueError(
                f"protocol.times must increase strictly: times[{i + 1}] = {t[i + 1]:g} s "
                f"follows times[{i}] = {t[i]:g} s"
            )
        lim = _AMPLITUDE.hi * 2.0
        if np.any(np.abs(x) > lim):
            i = int(np.argmax(np.abs(x)))
            raise ValueError(
                f"protocol.displacements[{i}] = {x[i]:g} m is out of range; "
                f"valid range [{-lim:g}, {lim:g}] m"
            )
        object.__setattr__(self, "times", _readonly(t))
        object.__setattr__(self, "displacements", _readonly(x))

    @property
    def n_samples(self) -> int:
        return int(self.times.size)

    @property
    def t(self) -> np.ndarray:
        return self.times

    @property
    def x(self) -> np.ndarray:
        return self.displacements

    @cached_property
    def xdot(self) -> np.ndarray:
        edge: Literal[1, 2] = 2 if self.times.size >= 3 else 1
        return _readonly(np.gradient(self.displacements, self.times, edge_order=edge))

    @cached_property
    def turn_index(self) -> int:
        return int(np.argmax(np.abs(self.displacements - self.displacements[0])))


Protocol = SinusoidProtocol | SampledProtocol


"""The explorer's arm mode without viser: its state, its link keys, its run, priced.

An arm is N bending modules in series (MODEL.md section 12, an extension, not in the paper):
:class:`ArmState` holds the number of modules, which are jammed and each module's wire tension
(kept for all :data:`MAX_MODULES` slots, so fewer modules and back keeps the values). A link
carries it as ``arm=3&jam=1,3&f_t2=2`` (:meth:`ArmState.to_query`, :func:`parse_arm_query`).
:func:`compute_arm` runs the arm and the same arm with none jammed (the reference of the
ratios) at the tab's steps per cycle and cycles, priced first against the tab's budget in
samples x modules x 2 runs. Refusals are ``ValueError`` naming the setting, its value and
the allowed range; a run that curls the arm raises :class:`~scalejam_core.arm.ArmRunError`
naming the module and the step.
"""

from __future__ import annotations

import dataclasses
import re
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from urllib.parse import parse_qsl, urlencode

from scalejam_core.arm import (
    MAX_MODULES,
    PATTERN_NAMES,
    Arm,
    ArmModule,
    ArmResult,
    default_protocol,
    pattern_modules,
    run_arm,
)
from scalejam_core.protocols import SinusoidProtocol, check_sample_budget
from scalejam_core.results import Ratios
from scalejam_core.scenario import Scenario, parse_number, quantity

from .nesting import nest, unnest

__all__ = ["ARM_KEY", "ARM_PIN_PREFIX", "DEFAULT_MODULES", "DEFAULT_TENSION", "JAM_KEY",
           "ArmComputed", "ArmState", "arm_pins_query", "arm_price", "check_arm", "compute_arm",
           "is_arm_key", "parse_arm_pins", "parse_arm_query", "tension_key"]

ARM_KEY = "arm"  # arm=N: the tab is in arm mode with N modules
JAM_KEY = "jam"  # jam=1,3 (or none, proximal, distal, all)
ARM_PIN_PREFIX = "armpin."  # armpin.A=<that pinned arm's own query>, as pin.A= for one module
DEFAULT_MODULES = 3  # a STIFF-FLOP manipulator has two or three modules
# The bending rows' jammed tension (Table 1, Figs. 4-7): each module's until changed.
DEFAULT_TENSION = 1.5  # [N]
DEFAULT_JAM = frozenset({1})  # the proximal module: a pattern to set beside "none" at once


def tension_key(i: int) -> str:
    """The link key of module ``i``'s tension (1 = proximal): ``f_t1``."""
    return f"f_t{i}"


_TENSION_KEYS = {tension_key(i): i for i in range(1, MAX_MODULES + 1)}


def is_arm_key(key: str) -> bool:
    """A query key the arm mode reads (not a scenario's): its own, and its pins'."""
    return key in (ARM_KEY, JAM_KEY) or key in _TENSION_KEYS or key.startswith(ARM_PIN_PREFIX)


def _modules(v: object) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_MODULES:
        raise ValueError(f"modules = {v!r}; an arm has 1 to {MAX_MODULES} modules "
                         "(a whole number)")
    return v


@dataclass(frozen=True)
class ArmState:
    """The arm a tab shows: ``modules`` in series, the numbers (1 = proximal) of the jammed
    ones, and each slot's wire tension [N] when jammed (an unjammed module's wire is slack)."""

    modules: int = DEFAULT_MODULES
    jam: frozenset[int] = DEFAULT_JAM
    tensions: tuple[float, ...] = field(default=(DEFAULT_TENSION,) * MAX_MODULES)

    def __post_init__(self) -> None:
        _modules(self.modules)
        object.__setattr__(self, "jam", pattern_modules(self.jam, self.modules))
        ts = tuple(self.tensions)
        if len(ts) != MAX_MODULES:
            raise ValueError(f"tensions: {len(ts)} values; one per module slot, "
                             f"{MAX_MODULES} in all")
        q = quantity("f_t")
        object.__setattr__(self, "tensions", tuple(
            q.check(tension_key(i + 1), t) for i, t in enumerate(ts)))
        try:  # section 12's refusals (rho >= 1, say) now, naming the module (1 = proximal)
            self.arm()
        except ValueError as e:
            raise ValueError(re.sub(r"modules\[(\d+)\]", lambda m: f"module {int(m[1]) + 1}",
                                    str(e))) from None

    def arm(self) -> Arm:
        """The core's arm: the jammed modules at their tensions, the others at 0 N."""
        return Arm(tuple(ArmModule(f_t=self.tensions[i] if i + 1 in self.jam else 0.0)
                         for i in range(self.modules)))

    def with_modules(self, n: int) -> ArmState:
        """``n`` modules; the jammed ones beyond them are dropped."""
        return dataclasses.replace(self, modules=_modules(n),
                                   jam=frozenset(k for k in self.jam if k <= n))

    def with_jam(self, module: int, jammed: bool) -> ArmState:
        return dataclasses.replace(
            self, jam=self.jam | {module} if jammed else self.jam - {module})

    def with_pattern(self, pattern: str | Iterable[int]) -> ArmState:
        return dataclasses.replace(self, jam=pattern_modules(pattern, self.modules))

    def with_tension(self, module: int, tension: float) -> ArmState:
        ts = list(self.tensions)
        ts[module - 1] = tension
        return dataclasses.replace(self, tensions=tuple(ts))

    @property
    def pattern(self) -> str:
        """The pattern's name (none, proximal, distal, all) or its module numbers ("1+3")."""
        for name in PATTERN_NAMES:
            if pattern_modules(name, self.modules) == self.jam:
                return name
        return "+".join(str(k) for k in sorted(self.jam))

    def to_query(self) -> str:
        """``arm=N&jam=...``, and the tensions of the shown modules that differ from 1.5 N."""
        items = [(ARM_KEY, str(self.modules)),
                 (JAM_KEY, ",".join(map(str, sorted(self.jam))) or "none")]
        items += [(tension_key(i + 1), f"{self.tensions[i]:g}") for i in range(self.modules)
                  if self.tensions[i] != DEFAULT_TENSION]
        return urlencode(items, safe=",")

    def command(self, steps: int, cycles: float) -> str:
        """The ``scalejam arm`` line that reruns this arm at these steps and cycles."""
        jam = ",".join(map(str, sorted(self.jam))) or "none"
        parts = [f"scalejam arm --modules {self.modules} --jam {jam} --steps {steps}"]
        if cycles != 1:
            parts.append(f"--set cycles={cycles:g}")
        parts += [f"--set {i}:f_t={self.tensions[i - 1]:g}" for i in sorted(self.jam)]
        return " ".join(parts)


def parse_arm_query(query: str) -> tuple[ArmState | None, list[str]]:
    """The arm state a link's arm keys give (None without ``arm=``) and what was refused in it
    (each refused part named; the default stands for it)."""
    pairs = [(k, v) for k, v in parse_qsl(query.lstrip("?"), keep_blank_values=True)
             if is_arm_key(k) and not k.startswith(ARM_PIN_PREFIX)]
    if not pairs:
        return None, []
    got = dict(pairs)
    errors: list[str] = []
    state = ArmState()
    if ARM_KEY not in got:
        return None, [f"{', '.join(k for k, _ in pairs)} without {ARM_KEY}=N: not an arm "
                      f"(arm=1 to {MAX_MODULES})"]
    try:
        state = state.with_modules(int(got[ARM_KEY]) if got[ARM_KEY].strip().isdigit()
                                   else got[ARM_KEY])  # type: ignore[arg-type]
    except ValueError as e:
        errors.append(f"{ARM_KEY}: {e}")
    if JAM_KEY in got:  # before the tensions: a slack module's tension is never refused
        try:
            state = state.with_pattern(got[JAM_KEY])
        except ValueError as e:
            errors.append(str(e))
    for key, text in got.items():
        i = _TENSION_KEYS.get(key)
        if i is None:
            continue
        try:
            state = state.with_tension(i, parse_number("f_t", text))
        except ValueError as e:
            errors.append(str(e).replace("f_t =", f"{key} =", 1))
    return state, errors


def parse_arm_pins(query: str, names: tuple[str, ...]) -> tuple[list[tuple[str, ArmState]],
                                                                list[str]]:
    """The pinned arms a query's ``armpin.<name>=<arm query>`` items give (``names``: the
    allowed ones, at most one each), and each refused pin named with the reason (a refused
    pin is dropped whole: it would not be the arm that was pinned)."""
    pins: list[tuple[str, ArmState]] = []
    errors: list[str] = []
    for key, text in parse_qsl(query.lstrip("?"), keep_blank_values=True):
        if not key.startswith(ARM_PIN_PREFIX):
            continue
        name, arm_query = unnest(key[len(ARM_PIN_PREFIX):], text)
        if name not in names or any(n == name for n, _ in pins):
            errors.append(f"arm pin {name[:20]!r} refused: an arm pin is one of "
                          f"{', '.join(names)}, each once")
            continue
        state, bad = parse_arm_query(arm_query)
        if state is None or bad:
            why = "; ".join(bad) or f"{arm_query[:60]!r} is not an arm's query (arm=N&jam=...)"
            errors.append(f"arm pin {name} refused: {why}")
            continue
        pins.append((name, state))
    return pins, errors


def arm_pins_query(pins: Iterable[tuple[str, ArmState]]) -> str:
    """``armpin.A=<A's query>&...``: what :func:`parse_arm_pins` reads back."""
    return urlencode([nest(ARM_PIN_PREFIX, name, p.to_query()) for name, p in pins])


@dataclass(frozen=True, eq=False)
class ArmComputed:
    """One arm run and the same arm with none jammed, at the tab's steps and cycles."""

    state: ArmState
    protocol: SinusoidProtocol
    result: ArmResult
    none: ArmResult
    ratios: Ratios  # the pattern over "none"
    seconds: float  # [s] the two runs' compute time
    pins: tuple[tuple[str, ArmComputed], ...] = ()  # pinned arms (A-D), at the same steps

    @property
    def command(self) -> str:
        return self.state.command(self.protocol.steps_per_cycle, self.protocol.cycles)


def arm_price(state: ArmState, n_samples: int) -> int:
    """Samples x modules x 2 runs (the pattern and "none")."""
    return n_samples * state.modules * 2


def _protocol(state: ArmState, scenario: Scenario) -> SinusoidProtocol:
    """The arm's stroke (7.5 mm x total length / 35 mm) at the tab's steps and cycles."""
    p = scenario.protocol
    cycles = p.cycles if isinstance(p, SinusoidProtocol) else 1
    return default_protocol(state.arm(), steps_per_cycle=p.steps_per_cycle, cycles=cycles)


def check_arm(state: ArmState, scenario: Scenario, *, max_samples: int, budget: int,
              pins: tuple[ArmState, ...] = ()) -> SinusoidProtocol:
    """The arm's protocol at ``scenario``'s steps and cycles, or ValueError: over the
    per-run samples, or the arm's two runs and its pins' over the tab's budget."""
    protocol = _protocol(state, scenario)
    check_sample_budget(protocol.n_samples, max_samples, cycles=protocol.cycles,
                        steps_per_cycle=protocol.steps_per_cycle)
    n = protocol.n_samples  # every arm's, at these steps and cycles
    cost = arm_price(state, n) + sum(arm_price(p, n) for p in pins)
    if cost > budget:
        what = f"{state.modules} modules" + (f", {len(pins)} pinned arm(s)" if pins else "")
        raise ValueError(
            f"the arm would take {cost:,} samples x modules x 2 runs ({n:,} samples, "
            f"{what}); this server's budget per tab is {budget:,}: fewer modules, cycles or "
            "steps per cycle" + (", or fewer pins" if pins else ""))
    return protocol


def _run(state: ArmState, protocol: SinusoidProtocol) -> ArmComputed:
    start = time.perf_counter()
    arm = state.arm()
    result = run_arm(arm, protocol)
    none = run_arm(arm.with_pattern("none", 0.0), protocol) if state.jam else result
    return ArmComputed(state, protocol, result, none, Ratios.of(result.metrics, none.metrics),
                       time.perf_counter() - start)


def compute_arm(state: ArmState, scenario: Scenario, *, max_samples: int, budget: int,
                pins: tuple[tuple[str, ArmState], ...] = (),
                cache: dict[tuple[ArmState, int, int], ArmComputed] | None = None
                ) -> ArmComputed:
    """Run ``state``'s arm and its "none" at ``scenario``'s steps and cycles (fixed steps),
    and each pinned arm (from ``cache`` when it holds one, which keeps only what the pins
    need), or ValueError: over the per-run samples, over the tab's budget, or out of
    section 12 (the pins' runs too)."""
    protocol = check_arm(state, scenario, max_samples=max_samples, budget=budget,
                         pins=tuple(p for _, p in pins))
    cache = {} if cache is None else cache
    pinned = []
    for name, p in pins:
        key = (p, protocol.steps_per_cycle, protocol.cycles)
        if key not in cache:
            cache[key] = _run(p, _protocol(p, scenario))
        pinned.append((name, cache[key]))
    keep = {(p, protocol.steps_per_cycle, protocol.cycles) for _, p in pins}
    for key in [k for k in cache if k not in keep]:
        del cache[key]
    return dataclasses.replace(_run(state, protocol), pins=tuple(pinned))

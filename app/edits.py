"""What a control's event means for the state: the :class:`app.controls.Handler` of a tab.

Each event becomes a function from the current scenario to a new one, handed to the tab's
:meth:`EditHost.change`; a numeric setting is refused with its reason (the control shows the
value in force again), widened if valid beyond the slider, and flagged if unusual.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

from scalejam_core.scenario import Scenario, parse_number, quantity

from .controls import DEFAULT_PRESET_OF_CASE, Controls, label_of, shown
from .page import Page

__all__ = ["EditHost", "Edits"]


class EditHost(Protocol):
    """What the edits need of their tab."""

    page: Page
    controls: Controls

    @property
    def state(self) -> Scenario: ...

    def change(self, make: Callable[[Scenario], Scenario], client: Any = None, *,
               reset: bool = False, refused: Callable[[str], None] | None = None) -> bool: ...


class Edits:
    """The controls' events, as changes of one tab's state."""

    def __init__(self, host: EditHost) -> None:
        self.host = host

    def on_setting(self, name: str, value: float, client: Any) -> None:
        self._edit(name, lambda s: s.with_values({name: float(value)}), client, value)

    def on_setting_text(self, name: str, text: str, client: Any) -> None:
        try:
            v = parse_number(name, text)
        except ValueError as e:
            self._refuse(name, str(e), client)
            return
        self._edit(name, lambda s: s.with_values({name: v}), client, v)

    def on_option(self, name: str, value: str, client: Any) -> None:
        self.host.change(lambda s: s.with_options(**{name: value}), client)

    def on_preset(self, name: str, client: Any) -> None:
        self.host.change(lambda s: s.with_preset(name), client, reset=True)

    def on_load_case(self, case: str, client: Any) -> None:
        if case != self.host.state.design.load.kind:
            self.host.change(lambda s: s.with_preset(DEFAULT_PRESET_OF_CASE[case]), client,
                             reset=True)

    def on_reading(self, reading: str, client: Any) -> None:
        self.host.change(lambda s: s.with_reading(reading), client)  # type: ignore[arg-type]

    def on_straight(self, straight: bool, client: Any) -> None:
        if straight:
            self.host.change(lambda s: s.with_values({"r_0": math.inf}), client)
        else:
            r_0 = float(self.host.controls.handles["r_0"].value)
            self.host.change(lambda s: s.with_values({"r_0": r_0}), client)

    def on_auto_steps(self, auto: bool, client: Any) -> None:
        steps = int(self.host.controls.handles["steps"].value)
        self.host.change(lambda s: s.with_steps(None if auto else steps), client)

    def on_steps(self, steps: float, client: Any) -> None:
        self.host.change(lambda s: s.with_steps(round(steps)), client)

    def on_reset(self, client: Any) -> None:
        self.host.change(lambda s: s.with_preset(s.preset), client, reset=True)

    def _refuse(self, name: str, why: str, client: Any) -> None:
        state = self.host.state
        self.host.page.notify(f"{label_of(name)}: refused", f"{why}. The last good value "
                              f"({shown(name, state.value(name)):g} "
                              f"{quantity(name).display_unit}) stays.".replace(" )", ")"),
                              "error", client)
        self.host.controls.restore(name, state)
        self.host.page.call("refused", *self.host.controls.box(name))  # select it: the next
        # key replaces the restored text

    def _edit(self, name: str, make: Callable[[Scenario], Scenario], client: Any,
              typed: float) -> None:
        """A numeric setting: refused with its reason, widened and flagged if unusual."""
        if not self.host.change(make, client,
                                refused=lambda why: self._refuse(name, why, client)):
            return
        controls = self.host.controls
        controls.set_label(name, label_of(name))  # a fitted ± no longer holds
        q = quantity(name)
        widened = controls.widen(name, typed)
        if q.ui and math.isfinite(typed) and not q.ui[0] <= typed <= q.ui[1]:
            self.host.page.notify(f"{label_of(name)} = {typed:g}: unusual value",
                                  f"The usual range is {q.ui[0]:g} to {q.ui[1]:g} "
                                  f"{q.display_unit}; the model runs it"
                                  + (" (the slider now reaches it)" if widened else "")
                                  + ", but check the value.", "warning", client)

"""Row by row (docs/strategies.md#beam-fields): a strategy for a beam field made of one strategy
per row, each made from the row's one-row config and world (``sim.field.row_config``) when the
body reaches the row. The loop hands it the current row's observation, in the row's frame of
space, and this class shifts its clock to the row's: a row's strategy sees time from the moment
the body reached the row, as a one-row run counts from its start. So each row's strategy runs
the paper's protocol on its row (force feedback senses, estimates, classifies, plans and tracks
at each row in turn, from the state the last row left), and what a strategy times from the
start (the optimiser's profiles, a time limit) counts from the row's."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from sim.sensing import Observation
from sim.strategies.base import Command, Strategy, StrategyReport

MIXED = "mixed"  # the field's mode when its rows were crossed in different modes


@dataclass
class RowByRow(Strategy):
    """One strategy per row, made by ``make_row(row)`` on the row's first observation."""

    make_row: Callable[[int], Strategy]
    name: str = "row_by_row"
    rows: list[Strategy] = field(default_factory=list)
    starts: list[float] = field(default_factory=list)  # s: when the body reached each row

    def control(self, obs: Observation) -> Command:
        while len(self.rows) <= obs.row:
            self.rows.append(self.make_row(len(self.rows)))
            self.starts.append(obs.t)
        t0 = self.starts[obs.row]
        contact = obs.first_contact_t
        local = obs._replace(
            t=obs.t - t0, first_contact_t=None if contact is None else contact - t0
        )
        return self.rows[obs.row].control(local)

    def control_start(self) -> float | None:
        """The current row's control start, on the run's clock (the loop marks each row's
        phases)."""
        start = self.rows[-1].control_start() if self.rows else None
        return None if start is None else start + self.starts[-1]

    def deliberate_pause(self, t: float) -> bool:
        return bool(self.rows) and self.rows[-1].deliberate_pause(t - self.starts[-1])

    def report(self) -> StrategyReport:
        reports = [s.report() for s in self.rows]
        modes = {r.mode for r in reports}
        return StrategyReport(
            mode=modes.pop() if len(modes) == 1 else MIXED if reports else None,
            rows=reports,
        )

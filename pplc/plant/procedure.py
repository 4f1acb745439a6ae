"""The dredging procedure: the stops the plant imposes, whoever holds the lever.

Some stops are not the operator's choice but part of how a cutter suction
dredger works. If the plant left them to the operator model, any controller
that never stops would gain that time for free, and a learned controller
would look better than it is (issue "A fair plant first"). So the plant holds
the swing at zero itself:

- **Carriage reset.** When the spud carriage has run its stroke (the compiled
  physics counts the reset at an arc end, ``S.CARRIAGE_RESETS``), the
  working spud goes up, the auxiliary spud down, the carriage back and the
  spuds change again: minutes. The k-th reset of a run lasts
  :func:`carriage_reset_duration_s` ``(params, seed, k)``, uniform in
  ``[carriage_reset_min_s, carriage_reset_max_s]``.
- **Anchor move.** On a schedule drawn from the seed alone
  (:func:`anchor_moves`): about ``anchor_moves_per_12h`` per 12 h, 10-20 min
  each. The swing is held from the scheduled second, not from the next arc
  end, so a slow controller cannot dodge one inside an evaluation horizon.

Nothing here depends on the actions: every controller meets the same k-th
reset duration and the same anchor schedule. Stops never overlap; they queue.
An anchor move due during a carriage reset starts when the reset ends (a
later one keeps its own scheduled time), and a carriage reset that comes up
while an anchor move has just begun (the swing still braking onto an arc end)
follows the move.

Timing, in the plant's step index ``k`` (the ``t`` the operator acts on,
log row ``k``): :meth:`Procedure.gate` turns the setpoint of a forced
second into 0, the setpoint in force, which the logs record as the action.
After each second :meth:`Procedure.update` looks at the carriage-reset counter
and the clock and decides the next second; the status flags
(``carriage_reset_flag``, ``anchor_move_flag``) of row ``k`` say whether
second ``k + 1`` is held, so a display that shows a flag means "the swing is
held", and the flag clears on the last held row.
"""

from __future__ import annotations

import math
from collections import deque

from pplc.plant.disturbances import rng_for
from pplc.plant.params import KEY_PROCEDURE, PlantParams

CARRIAGE_RESET, ANCHOR_MOVE = "carriage_reset", "anchor_move"
KINDS = (CARRIAGE_RESET, ANCHOR_MOVE)
SHIFT_S = 12 * 3600.0
#: Substreams of ``KEY_PROCEDURE``: one generator per carriage reset and per anchor move.
STREAM_RESET, STREAM_ANCHOR = 0, 1


def carriage_reset_duration_s(params: PlantParams, seed: int, k: int) -> int:
    """Seconds the k-th carriage reset (0-based) of a run holds the swing; from the seed and k only."""
    pr = params.procedure
    lo, hi = pr.carriage_reset_min_s, max(pr.carriage_reset_max_s, pr.carriage_reset_min_s)
    return int(round(rng_for(seed, KEY_PROCEDURE, STREAM_RESET, k).uniform(lo, hi)))


def _anchor_draws(params: PlantParams, seed: int, k: int) -> tuple[float, int]:
    """(gap before the k-th anchor move in s, its duration in s), from the seed and k only."""
    pr = params.procedure
    rng = rng_for(seed, KEY_PROCEDURE, STREAM_ANCHOR, k)
    mean_gap = SHIFT_S / max(pr.anchor_moves_per_12h, 1e-9)
    if k == 0:
        gap = mean_gap * rng.uniform(pr.anchor_first_min_share, 1.0)
    else:
        gap = mean_gap * rng.uniform(1.0 - pr.anchor_gap_spread, 1.0 + pr.anchor_gap_spread)
    lo, hi = pr.anchor_move_min_s, max(pr.anchor_move_max_s, pr.anchor_move_min_s)
    return gap, int(round(rng.uniform(lo, hi)))


def anchor_moves(params: PlantParams, seed: int, until_s: float) -> list[tuple[int, int]]:
    """The scheduled anchor moves ``(start second, duration s)`` before ``until_s``.

    Gaps run from scheduled start to scheduled start, so the schedule does not
    move when a move has to wait for a carriage reset.
    """
    if params.procedure.anchor_moves_per_12h <= 0.0:
        return []
    out, t, k = [], 0.0, 0
    while True:
        gap, duration = _anchor_draws(params, seed, k)
        t = float(math.ceil(t + gap))  # whole seconds, as Procedure schedules them
        if t >= until_s:
            return out
        out.append((int(t), duration))
        k += 1


class Procedure:
    """The procedure state of one plant: the stop in force, its queue, the schedule, the record.

    Attributes
    ----------
    mode : ``""``, ``"carriage_reset"`` or ``"anchor_move"``: the stop in force.
    remaining_s : seconds of it still to hold.
    events : ``(kind, first held second, end second)`` of every stop begun.
    held_s : seconds held so far per kind.
    """

    def __init__(self, params: PlantParams, seed: int, resets_so_far: float = 0.0):
        self.params = params
        self.seed = int(seed)
        self.mode = ""
        self.remaining_s = 0
        self.queue: deque[tuple[str, int]] = deque()
        self.resets_seen = int(resets_so_far)
        self.resets_handled = 0  # k of the next carriage reset's duration
        self.anchor_k = 0
        self.anchor_due_s = math.inf
        self._anchor_duration = 0
        if params.procedure.anchor_moves_per_12h > 0.0:
            gap, self._anchor_duration = _anchor_draws(params, self.seed, 0)
            self.anchor_due_s = float(math.ceil(gap))
        self.events: list[tuple[str, int, int]] = []
        self.held_s = dict.fromkeys(KINDS, 0)

    def gate(self, setpoint_m_min: float) -> float:
        """The setpoint that reaches the winches this second: 0 while a stop is in force."""
        if self.remaining_s > 0:
            self.remaining_s -= 1
            self.held_s[self.mode] += 1
            return 0.0
        return setpoint_m_min

    def update(self, next_s: int, carriage_resets: float) -> bool:
        """After a second: queue new carriage resets and due anchor moves, start the next stop.

        ``next_s`` is the index of the coming second; returns True when the
        stop in force (and so the status flags) changed.
        """
        if (
            (self.remaining_s > 0 or (not self.mode and not self.queue))
            and carriage_resets == self.resets_seen
            and next_s < self.anchor_due_s
        ):
            return False  # the common second: nothing new
        changed = False
        if self.mode and self.remaining_s <= 0:
            self.mode = ""
            changed = True
        while self.resets_seen < int(carriage_resets):
            self.resets_seen += 1
            d = carriage_reset_duration_s(self.params, self.seed, self.resets_handled)
            self.resets_handled += 1
            self.queue.append((CARRIAGE_RESET, d))
        if next_s >= self.anchor_due_s:  # due: it starts now or after the stop in force
            self.queue.append((ANCHOR_MOVE, self._anchor_duration))
            self.anchor_k += 1
            gap, self._anchor_duration = _anchor_draws(self.params, self.seed, self.anchor_k)
            self.anchor_due_s = float(math.ceil(self.anchor_due_s + gap))
        while not self.mode and self.queue:
            kind, d = self.queue.popleft()
            if d <= 0:
                continue
            self.mode, self.remaining_s = kind, d
            self.events.append((kind, int(next_s), int(next_s + d)))
            changed = True
        return changed

    def flags(self) -> tuple[float, float]:
        """(carriage_reset_flag, anchor_move_flag) for the row just made: is the next second held?"""
        on = self.remaining_s > 0
        return float(on and self.mode == CARRIAGE_RESET), float(on and self.mode == ANCHOR_MOVE)

    # ------------------------------------------------------------ snapshots
    def snapshot(self) -> dict:
        """Copy of everything that changes (for :meth:`pplc.plant.core.Plant.snapshot`)."""
        return {
            "mode": self.mode,
            "remaining_s": self.remaining_s,
            "queue": list(self.queue),
            "resets_seen": self.resets_seen,
            "resets_handled": self.resets_handled,
            "anchor_k": self.anchor_k,
            "anchor_due_s": self.anchor_due_s,
            "anchor_duration": self._anchor_duration,
            "events": list(self.events),
            "held_s": dict(self.held_s),
        }

    def restore(self, snap: dict) -> None:
        self.mode = snap["mode"]
        self.remaining_s = snap["remaining_s"]
        self.queue = deque(snap["queue"])
        self.resets_seen = snap["resets_seen"]
        self.resets_handled = snap["resets_handled"]
        self.anchor_k = snap["anchor_k"]
        self.anchor_due_s = snap["anchor_due_s"]
        self._anchor_duration = snap["anchor_duration"]
        self.events = list(snap["events"])
        self.held_s = dict(snap["held_s"])

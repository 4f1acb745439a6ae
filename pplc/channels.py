"""Channel roles, units and alarm limits: the one reader of the channel table.

A log has one *target* channel (the slurry concentration), one *action*
channel (the swing-speed setpoint) and one channel for each of the five safety
concerns of the source study (§4.3.2). Each concern is directional: the
concentration/density, the two motor currents and the suction vacuum have an
upper alarm, the pipeline flow velocity a lower one.

Ingest decides the roles once and writes them, with units and alarm limits, to
``clean/channels.csv`` (columns :data:`CHANNEL_TABLE_COLUMNS`); every later
stage learns them through :func:`read_channel_table`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from pplc.io import UserInputError, read_table

#: The five safety concerns, in the order of the source's evaluation vector,
#: with the side on which their alarm lies ("high": alarm above, "low": below).
SAFETY_CONCERNS: dict[str, str] = {
    "density": "high",
    "cutter_current": "high",
    "pump_current": "high",
    "vacuum": "high",
    "velocity": "low",
}

#: Columns of ``channels.csv`` (raw and clean), in order.
CHANNEL_TABLE_COLUMNS = (
    "name",
    "unit",
    "subsystem",
    "description",
    "alarm_low",
    "alarm_high",
    "role",
    "concern",
)

ROLES = ("target", "action", "safety", "")


@dataclass
class Roles:
    """Which column plays which part."""

    timestamp: str
    target: str
    action: str
    safety: dict[str, str] = field(default_factory=dict)  # concern -> column

    def columns(self) -> list[str]:
        return [self.target, self.action, *self.safety.values()]

    def as_dict(self) -> dict:
        return {
            "timestamp": self.timestamp,
            "target": self.target,
            "action": self.action,
            "safety": dict(self.safety),
        }


@dataclass(frozen=True)
class ChannelTable:
    """The clean channel table: roles, units and alarm limits of every kept channel."""

    frame: pd.DataFrame  # indexed by name, CHANNEL_TABLE_COLUMNS without "name"
    path: Path | None = None

    @property
    def names(self) -> list[str]:
        return [str(n) for n in self.frame.index]

    def _only(self, role: str) -> str:
        names = [str(n) for n in self.frame.index[self.frame["role"] == role]]
        if len(names) != 1:
            raise UserInputError(
                f"expected exactly one channel with role '{role}', found {len(names)}", file=self.path
            )
        return names[0]

    @property
    def target(self) -> str:
        return self._only("target")

    @property
    def action(self) -> str:
        return self._only("action")

    @property
    def safety(self) -> dict[str, str]:
        """Concern -> channel, in the order of :data:`SAFETY_CONCERNS` (concerns with no channel omitted)."""
        rows = self.frame[self.frame["concern"].isin(list(SAFETY_CONCERNS))]
        by_concern = {str(c): str(n) for n, c in rows["concern"].items()}
        return {c: by_concern[c] for c in SAFETY_CONCERNS if c in by_concern}

    def roles(self, timestamp: str = "timestamp") -> Roles:
        return Roles(timestamp=timestamp, target=self.target, action=self.action, safety=self.safety)

    def unit(self, name: str) -> str:
        return str(self.frame["unit"].get(name, "") or "") if name in self.frame.index else ""

    def units(self, names) -> dict[str, str]:
        return {n: self.unit(n) for n in names}

    def alarm(self, name: str, side: str) -> float:
        """The alarm limit of ``name`` on ``side`` ("high"/"low"); NaN where there is none."""
        if name not in self.frame.index:
            return math.nan
        value = self.frame.at[name, "alarm_high" if side == "high" else "alarm_low"]
        return float(value) if pd.notna(value) else math.nan

    def concern_of(self, name: str) -> str:
        return str(self.frame["concern"].get(name, "") or "") if name in self.frame.index else ""

    def role_of(self, name: str) -> str:
        return str(self.frame["role"].get(name, "") or "") if name in self.frame.index else ""


def read_channel_table(path) -> ChannelTable:
    """Read a channel table (``channels.csv``); a missing ``name`` column is a user error.

    Missing optional columns are filled in (empty text, NaN alarms), so a
    user's own minimal table (name, unit, alarms) serves as well as the
    plant's.
    """
    path = Path(path)
    table = read_table(path)
    if "name" not in table.columns:
        raise UserInputError("channel table has no 'name' column", file=path, column="name")
    for col in CHANNEL_TABLE_COLUMNS:
        if col not in table.columns:
            table[col] = math.nan if col.startswith("alarm") else ""
    for col in ("alarm_low", "alarm_high"):
        table[col] = pd.to_numeric(table[col], errors="coerce")
    for col in ("unit", "subsystem", "description", "role", "concern"):
        table[col] = table[col].astype(object).where(table[col].notna(), "").astype(str)
    table["name"] = table["name"].astype(str)
    return ChannelTable(table[list(CHANNEL_TABLE_COLUMNS)].set_index("name"), path)

"""Channel roles shared by the plant, ingest and the learning stages.

A log has one *target* channel (the slurry concentration), one *action*
channel (the swing-speed setpoint) and one channel for each of the five safety
concerns of the source study (§4.3.2). Each concern is directional: the
concentration/density, the two motor currents and the suction vacuum have an
upper alarm, the pipeline flow velocity a lower one.
"""

from __future__ import annotations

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

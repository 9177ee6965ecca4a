"""The onboard log's parameters (autopilot/onboard_log.py writes the log; this module holds only
the declarations, so that the parameter registry, ``autopilot.tunables``, stays free of MAVLink).
"""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.tunable import tunable


@dataclass
class OnboardLogConfig:
    """The onboard log's parameters (read at start)."""

    enabled: bool = tunable(
        True, "bool", name="LOG_TLOG", reboot_required=True,
        doc="1: write the telemetry log of both links in the state directory (logs/), as "
            "ArduPilot logs by default; 0: no log")
    file_mb: float = tunable(
        10.0, "MB", 0.01, 1000.0, name="LOG_FILE_MB", reboot_required=True,
        doc="a log file is closed and the next one opened at this size (about 70 minutes of "
            "both links in real time: 2.4 kB/s measured with one ground-station link)")
    max_files: float = tunable(
        20, "-", 1, 500, name="LOG_MAX_FILES", reboot_required=True,
        doc="the newest this many log files are kept, older ones deleted (ArduPilot's "
            "LOG_MAX_FILES)")

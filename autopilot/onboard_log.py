"""The onboard log: a MAVLink telemetry log of both links, written by default.

Every frame the autopilot sends or receives on the vehicle link and on each ground-station link
goes into ``<state dir>/logs/NNNNNNNN.tlog`` (:class:`mavlink_bridge.tlog.TelemetryLog`,
pymavlink's format: ``mavlogdump.py`` reads it), rotated at ``LOG_FILE_MB`` and kept to the
``LOG_MAX_FILES`` newest; the ground station lists, downloads and erases the logs with the log
protocol (:mod:`mavlink_bridge.log_protocol`; MAVProxy ``log list``, ``log download N``).
``docs/ground-station.md#onboard-log`` describes it, with its cost.
"""
from __future__ import annotations

import os

from autopilot.log_config import OnboardLogConfig
from mavlink_bridge.log_protocol import LogServer
from mavlink_bridge.tlog import TelemetryLog


def open_onboard_log(state_dir: str, config: OnboardLogConfig, links) -> TelemetryLog | None:
    """Open the log in ``state_dir``/logs and make it every link's recorder; None if disabled.

    Raises
    ------
    OSError
        If the directory or file cannot be created.
    """
    if not config.enabled:
        return None
    log = TelemetryLog(os.path.join(state_dir, "logs"), int(config.file_mb * 1e6),
                       int(config.max_files))
    for link in links:
        link.recorder = log.record
    return log


def serve_logs(gcs, log: TelemetryLog) -> None:
    """Answer the log protocol on the ground-station server ``gcs`` from ``log``."""
    gcs.log_server = LogServer(log, send=gcs.send_to)

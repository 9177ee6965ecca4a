"""Issue 13, point 5: the onboard telemetry log and the log protocol; GPS_RAW_INT.

- ``mavlink_bridge.tlog.TelemetryLog``: pymavlink's ``.tlog`` format (read back with
  ``mavutil``), rotation at the size limit, the newest files kept;
- the running stack writes the log of both links by default; MAVProxy ``log list`` and
  ``log download`` fetch it over real UDP, and ``mavlogdump.py`` reads the downloaded file:
  frames of the vehicle link (GPS_INPUT) and of the ground-station link (GPS_RAW_INT with the
  GPS record's fix type and satellites) are in it.
"""
import importlib.util
import os
import subprocess
import sys

import pytest

from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.tlog import TelemetryLog
from tests.test_real_clients import consoles  # noqa: F401 (fixture)
from tests.test_real_clients_guided import _stack
from tests.test_real_clients_arming import _mavproxy


def _frame(seq=0):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.seq = seq
    return mavlink.MAVLink_heartbeat_message(11, 3, 1, 4, 3, 3).pack(mav)


def test_tlog_is_pymavlinks_format_and_rotates(tmp_path):
    from pymavlink import mavutil
    clock = iter(1.7e9 + 0.1 * i for i in range(10000))
    log = TelemetryLog(str(tmp_path), max_bytes=2000, keep=3, clock=lambda: next(clock))
    frame = _frame()
    per_file = -(-2000 // (8 + len(frame)))        # records until a file reaches 2000 bytes
    for i in range(8 * per_file - 1):              # eight files
        log.record(_frame(i % 256))
    log.close()
    logs = log.logs()
    assert [lg.number for lg in logs] == [6, 7, 8]     # the three newest kept
    assert all(lg.size <= 2000 + 8 + len(frame) for lg in logs)
    reader = mavutil.mavlink_connection(logs[0].path)
    first = reader.recv_match(type="HEARTBEAT")
    assert first is not None and first.type == 11 and first.get_srcSystem() == 1
    assert abs(first._timestamp - (1.7e9 + 0.1 * 5 * per_file)) < 1e-3
    # A restart opens the next number; LOG_ERASE keeps only the one being written.
    again = TelemetryLog(str(tmp_path), max_bytes=2000, keep=3)
    assert again.current_number == 9
    assert [lg.number for lg in again.logs()] == [7, 8, 9]     # 6 pruned at the opening
    assert again.erase() == 2 and [lg.number for lg in again.logs()] == [9]
    again.close()


def test_tlog_refuses_bad_limits(tmp_path):
    with pytest.raises(ValueError, match="max_bytes"):
        TelemetryLog(str(tmp_path), max_bytes=0, keep=3)


def test_mavproxy_log_list_and_download_of_the_onboard_log(processes, consoles, tmp_path):
    if importlib.util.find_spec("MAVProxy") is None:
        pytest.skip("MAVProxy is not installed (see docs/real-clients.md)")
    ap, gport = _stack(processes, tmp_path)
    mp = _mavproxy(consoles, tmp_path, gport)
    mp.expect(r"Received \d+ parameters", 30)
    mark = mp.mark()
    mp.send("log list")
    found = mp.expect(r"Log (\d+)\s+numLogs (\d+) lastLog (\d+) size (\d+)", 10, mark)
    number = int(found.group(3))
    out = tmp_path / "mavproxy" / "down.tlog"
    mark = mp.mark()
    mp.send(f"log download {number} down.tlog")
    try:
        mp.expect(r"Finished downloading", 60, mark)
    except AssertionError as exc:
        raise AssertionError(f"{exc}\n{ap.output()}") from None
    print(mp.transcript())
    size = out.stat().st_size
    assert size >= int(found.group(4)) > 0
    dump = subprocess.run(
        [sys.executable, os.path.join(os.path.dirname(sys.executable), "mavlogdump.py"),
         "--types", "GPS_INPUT,GPS_RAW_INT,HEARTBEAT", str(out)],
        capture_output=True, text=True, timeout=120)
    assert dump.returncode == 0, dump.stderr
    lines = dump.stdout.splitlines()
    print("\n".join(lines[:3] + ["..."] + [ln for ln in lines if "GPS_RAW_INT" in ln][:2]))
    assert any("GPS_INPUT" in ln for ln in lines)          # the vehicle link, received
    raw = [ln for ln in lines if "GPS_RAW_INT" in ln]       # the GCS link, sent
    assert raw and "fix_type : 3" in raw[-1] and "satellites_visible : 0" not in raw[-1], raw[-1:]

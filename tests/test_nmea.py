"""NMEA 0183 (issue 12): the decoder and encoder (pynmea2 underneath), the transports over real
sockets, the SITL's ``--nmea-out``, and the autopilot sailing on NMEA instruments end to end
(``--board nmea:``) with its commands on the vehicle link."""
import datetime
import json
import math
import socket
import threading
import time

import pytest

from mavlink_bridge import vehicle_records as vr
from mavlink_bridge.link_urls import LinkUrlError
from mavlink_bridge.nmea_decode import KNOT_MPS, NmeaDecoder
from mavlink_bridge.nmea_encode import sentences
from mavlink_bridge.nmea_link import NmeaInput, NmeaOutput, nmea_address
from tools.hil import free_udp_port, python_module, wait_for

UTC0 = datetime.datetime(2026, 1, 1, tzinfo=datetime.timezone.utc)
GPS = vr.GpsRecord(1.2, 38.8712345, 121.5312345, 3.0, 0.5, 3 * math.cos(0.5), 3 * math.sin(0.5),
                   3, 12, 1.5)
ATT = vr.AttitudeRecord(1.25, -0.1, -2.0, 0.0, 0.05)
WIND = vr.ApparentWindRecord(1.3, 9.5, -0.7)


def _feed(decoder, recs, now=None):
    out = []
    for rec in recs:
        text = "".join(sentences(rec, UTC0))
        out += decoder.feed(text.encode(), rec.time_s if now is None else now)
    return out


def test_round_trip_of_every_measurement():
    """A record -> its sentences -> the same record, to the sentences' resolution."""
    d = NmeaDecoder(datagrams=True)
    gps, att, wind = _feed(d, [GPS, ATT, WIND])
    assert isinstance(gps, vr.GpsRecord) and gps.time_s == GPS.time_s
    assert gps.lat_deg == pytest.approx(GPS.lat_deg, abs=1e-7)
    assert gps.lon_deg == pytest.approx(GPS.lon_deg, abs=1e-7)
    assert gps.sog_mps == pytest.approx(3.0, abs=0.001)
    assert gps.cog_rad == pytest.approx(0.5, abs=2e-4)
    assert (gps.fix_type, gps.satellites) == (3, 12)        # GGA qualifies the RMC after it
    assert gps.eph_m == pytest.approx(1.5, abs=0.01)
    assert att.heading_rad == pytest.approx(-2.0, abs=2e-4)
    assert att.roll_rad == pytest.approx(-0.1, abs=2e-4)
    assert att.yaw_rate_rps == pytest.approx(0.05, abs=1e-5)
    assert wind.speed_mps == pytest.approx(9.5, abs=0.005)
    assert wind.angle_rad == pytest.approx(-0.7, abs=2e-4)   # FROM the port bow: negative
    assert d.counters["records"] == 3
    assert d.counters["type:VWR"] == 1                      # read, but MWV is the source
    assert not any(k in d.counters for k in ("invalid", "bad_checksum", "unparsable"))


def test_checksums_are_checked_and_bad_sentences_counted():
    d = NmeaDecoder()
    good = "".join(sentences(WIND, UTC0)).splitlines()[0]           # $WIMWV...*hh
    corrupt = good.replace("9.50", "9.60")                           # checksum now wrong
    lines = [corrupt, good.split("*")[0], "garbage", "$" + "X" * 300, good]
    out = d.feed(("\r\n".join(lines) + "\r\n").encode(), 5.0)
    assert len(out) == 1 and out[0].speed_mps == pytest.approx(9.5)
    assert (d.counters["bad_checksum"], d.counters["no_checksum"], d.counters["unparsable"],
            d.counters["overlong"]) == (1, 1, 1, 1)
    reasons = [r for r, _ in d.stats()["recent_bad"]]
    assert reasons == ["bad_checksum", "no_checksum", "unparsable", "overlong"]


def test_stream_framing_keeps_a_sentence_split_across_reads():
    d = NmeaDecoder(datagrams=False)
    text = "".join(sentences(WIND, UTC0)).encode()
    assert d.feed(text[:10], 1.0) == []
    out = d.feed(text[10:], 1.0)
    assert len(out) == 1 and d.counters["sentences"] == 2


def test_real_instrument_sentences_and_sources():
    """Sentences as instruments write them: RMC with a variation, HDG, HDM, MWV in knots,
    MWV T (ignored), VWR standing in when no MWV R comes, a void RMC."""
    d = NmeaDecoder()

    def one(line, now):
        import pynmea2
        body = line.lstrip("$")
        msg = pynmea2.parse(f"${body}*{pynmea2.NMEASentence.checksum(body):02X}")
        return d.feed((str(msg) + "\r\n").encode(), now)

    fix = one("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W", 1.0)[0]
    assert fix.lat_deg == pytest.approx(48.1173, abs=1e-4)
    assert fix.sog_mps == pytest.approx(22.4 * KNOT_MPS)
    assert fix.fix_type == 3 and fix.eph_m == 10.0                   # no GGA: no HDOP
    hdg = one("IIHDG,100.0,2.0,E,3.1,W", 1.1)[0]                      # 100 + 2 - 3.1
    assert math.degrees(hdg.heading_rad) == pytest.approx(98.9)
    assert one("IIHDM,100.0,M", 1.2) == []                            # HDG is talking
    hdm = one("IIHDM,100.0,M", 4.0)[0]                                # + RMC's variation
    assert math.degrees(hdm.heading_rad) == pytest.approx(96.9)
    w = one("WIMWV,045.0,R,10.0,N,A", 4.1)[0]
    assert w.speed_mps == pytest.approx(10 * KNOT_MPS) and w.angle_rad == pytest.approx(
        math.radians(45))
    assert one("WIMWV,200.0,T,10.0,N,A", 4.2) == [] and d.counters["true_wind_ignored"] == 1
    assert one("WIVWR,030.0,L,10.0,N,5.1,M,18.5,K", 4.3) == []       # MWV R is fresh
    vwr = one("WIVWR,030.0,L,10.0,N,5.1,M,18.5,K", 9.0)[0]
    assert vwr.angle_rad == pytest.approx(math.radians(-30)) and vwr.speed_mps == 5.1
    assert one("GPRMC,123520,V,,,,,,,230394,,", 9.1) == []           # void fix
    assert d.counters["invalid"] == 1


def test_nmea_urls():
    assert nmea_address("udp:10110").url == "udpin:0.0.0.0:10110"
    assert nmea_address("udp:127.0.0.1:2000", output=True).url == "udpout:127.0.0.1:2000"
    assert nmea_address("/dev/ttyUSB0").baud == 4800
    assert nmea_address("/dev/ttyUSB0,38400").baud == 38400
    assert nmea_address("tcp:127.0.0.1:10110").kind == "tcp"
    for bad, output in (("udp:10110", True), ("udpout:1.2.3.4:5", False), ("nmea", False)):
        with pytest.raises(LinkUrlError):
            nmea_address(bad, output)


def test_udp_input_from_a_real_socket():
    port = free_udp_port()
    inp = NmeaInput(f"udp:127.0.0.1:{port}")
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for rec in (GPS, ATT, WIND):
                s.sendto("".join(sentences(rec, UTC0)).encode(), ("127.0.0.1", port))
            s.sendto(b"$GPRMC,broken*00\r\n", ("127.0.0.1", port))
        got = []
        assert wait_for(lambda: got.extend(inp.recv(7.0)) or len(got) >= 3, 5.0)
        assert [type(r) for r in got] == [vr.GpsRecord, vr.AttitudeRecord, vr.ApparentWindRecord]
        assert all(r.time_s == 7.0 for r in got)                    # stamped on arrival
        assert wait_for(lambda: inp.recv(7.0) == [] and inp.stats().get("invalid", 0)
                        + inp.stats().get("bad_checksum", 0) >= 1, 5.0)
    finally:
        inp.close()


def test_tcp_server_output_to_tcp_client_input():
    """``tcpin`` output (a multiplexer's port 10110) served to a ``tcp:`` input."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    out = NmeaOutput(f"tcpin:127.0.0.1:{port}")
    inp = None
    try:
        inp = NmeaInput(f"tcp:127.0.0.1:{port}")
        got = []

        def pump():
            out.send(sentences(WIND, UTC0))
            got.extend(inp.recv(3.0))
            return got

        assert wait_for(pump, 5.0, interval=0.05)
        assert isinstance(got[0], vr.ApparentWindRecord)
    finally:
        if inp is not None:
            inp.close()
        out.close()


class _Listener:
    """A UDP socket collecting datagrams in a thread (a chart plotter)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.lines = []
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop:
            try:
                data, _ = self.sock.recvfrom(65536)
            except OSError:
                continue
            self.lines += data.decode("ascii").splitlines()

    def close(self):
        self.stop = True
        self.thread.join(2.0)
        self.sock.close()


def test_sitl_nmea_out_rates_and_checksums(processes, tmp_path):
    """``python -m sitl --nmea-out udp:HOST:PORT`` in real time: every sentence checksummed, at
    the sensors' rates (GPS 5 Hz, compass 20 Hz, anemometer 10 Hz)."""
    import pynmea2
    listener = _Listener()
    port = free_udp_port()
    try:
        processes("autopilot", python_module(
            "autopilot", "--vehicle", f"udpout:127.0.0.1:{port}", "--no-gcs", "--state-dir",
            str(tmp_path / "state"), "--home", "38.87,121.53"))
        sitl = processes("sitl", python_module(
            "sitl", "--vehicle", f"udpin:127.0.0.1:{port}", "--max-time", 6,
            "--nmea-out", f"udp:127.0.0.1:{listener.port}"))
        assert sitl.wait(60) == 0, sitl.output()
        time.sleep(0.3)
    finally:
        listener.close()
    kinds = {}
    for line in listener.lines:
        msg = pynmea2.parse(line, check=True)                      # raises on a bad checksum
        kinds[msg.sentence_type] = kinds.get(msg.sentence_type, 0) + 1
    print(kinds)
    assert set(kinds) == {"RMC", "GGA", "VTG", "HDT", "XDR", "ROT", "MWV", "VWR"}
    assert 28 <= kinds["RMC"] <= 32 and kinds["GGA"] == kinds["RMC"] == kinds["VTG"]
    assert 118 <= kinds["HDT"] <= 122 and kinds["XDR"] == kinds["ROT"] == kinds["HDT"]
    assert 58 <= kinds["MWV"] <= 62 and kinds["VWR"] == kinds["MWV"]


def _lockstep_nmea(processes, tmp_path, scenario, max_time, *sitl_extra, inject=None):
    """The SITL in lockstep with --nmea-out, the autopilot on --board nmea: with the scenario's
    mission; returns (autopilot output, its stats JSON)."""
    from tests.test_hil import _autopilot
    vport, nport = free_udp_port(), free_udp_port()
    stats = tmp_path / "stats.json"
    ap = processes("autopilot", _autopilot(
        f"udpout:127.0.0.1:{vport}", tmp_path, "--board", f"nmea:udp:127.0.0.1:{nport}",
        "--stats", str(stats)))
    sitl = processes("sitl", python_module(
        "sitl", "--scenario", scenario, "--lockstep", "--vehicle", f"udpin:127.0.0.1:{vport}",
        "--max-time", max_time, "--nmea-out", f"udp:127.0.0.1:{nport}", *sitl_extra))
    if inject is not None:
        assert wait_for(lambda: "following the simulation clock" in ap.output(), 60)
        inject(nport)
    assert sitl.wait(300) == 0, sitl.output()
    ap.stop()
    return ap.output(), json.loads(stats.read_text())


def test_stale_nmea_triggers_the_sensor_failsafe_and_bad_input_is_reported(processes, tmp_path):
    """A compass outage (the SITL's NMEA goes silent with it) fails safe exactly as on the
    vehicle link and clears when the sentences return; corrupted sentences sent into the
    autopilot's NMEA port are counted in its statistics and lose nothing."""
    from tests.test_hil import RECT

    def inject(port):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for _ in range(5):
                s.sendto(b"$HEHDT,123.4,T*00\r\n$GPRMC,no,checksum\r\n", ("127.0.0.1", port))

    out, stats = _lockstep_nmea(processes, tmp_path, RECT, 60, "--outage", "ahrs:30:5",
                                inject=inject)
    print(out)
    assert "failsafe (ahrs)" in out and "failsafe cleared" in out.split("failsafe (ahrs)")[1]
    nmea = stats["board"]["nmea"]
    print(nmea)
    assert nmea["bad_checksum"] >= 5 and nmea["no_checksum"] >= 5
    assert nmea["ignored_link_measurements"] > 0
    assert stats["failsafe_events"] >= 1
    assert nmea["records"] > 0.9 * (60 * (5 + 20 + 10) - 5 * 20)   # all but the outage's


@pytest.mark.timeout(900)
def test_rectangle_sailed_through_nmea_matches_a_normal_run(tmp_path):
    """End to end over real sockets: the SITL's NMEA out -> the autopilot's NMEA adapter -> the
    (quarter-size) rectangle sailed, the commands on the vehicle link; its summary figures
    against the same scenario run normally (in process, the vehicle-link records)."""
    from tests.test_ardupilot_json import SMALL_RECTANGLE
    from tools.run import run_in_process, run_processes
    from tools.scenario import load_scenario

    sc = load_scenario(SMALL_RECTANGLE)
    nmea = run_processes(sc, json_path=str(tmp_path / "nmea.json"), board="nmea")
    normal = run_in_process(sc)
    for res in (normal, nmea):
        print({k: res[k] for k in ("mission_complete", "waypoints_reached", "travel_time_s",
                                   "tacks", "gybes", "max_heel_deg")},
              [round(leg["xte_rms_m"], 2) for leg in res["legs"]])
    assert nmea["board"] == "nmea" and nmea["mission_complete"], nmea["waypoints_reached"]
    assert nmea["waypoints_reached"] == normal["waypoints_reached"] == [1, 2, 3, 4]
    assert nmea["travel_time_s"] == pytest.approx(normal["travel_time_s"], rel=0.15)
    for a, b in zip(nmea["legs"], normal["legs"]):
        assert a["xte_rms_m"] < b["xte_rms_m"] + 5.0
    assert nmea["processes"]["stats"]["board"]["nmea"].get("bad_checksum", 0) == 0

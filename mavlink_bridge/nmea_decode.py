"""NMEA 0183 instruments -> vehicle-link records (docs/real-boat.md#nmea-0183-sentences).

:class:`NmeaDecoder` takes the bytes of an NMEA 0183 stream (serial, TCP, UDP datagrams), cuts them
into sentences, has pynmea2 check each checksum and parse it, and turns what the instruments say
into the records the autopilot already consumes (:mod:`mavlink_bridge.vehicle_records`):

- ``GpsRecord`` on every RMC (position, speed and course over ground; fix quality, satellites and
  HDOP from the latest GGA); from GGA + VTG when the receiver sends no RMC;
- ``AttitudeRecord`` on every heading sentence: HDT (true), else HDG (magnetic + deviation +
  variation), else HDM (magnetic + the variation of RMC); heel from the latest XDR ``ROLL``
  transducer (0 without one), yaw rate from the latest ROT, roll rate from the heel's change;
- ``ApparentWindRecord`` on every MWV with reference R; VWR only while no MWV R arrives. MWV T
  (true wind) is counted and ignored: the autopilot estimates the true wind itself.

NMEA sentences carry no sampling time a receiver can trust (RMC's UTC is the fix's, the others
have none), so every record is stamped with the arrival time the caller gives (``now_s``), on the
caller's clock. Nothing malformed raises: every sentence that does not become a record is counted
in :attr:`NmeaDecoder.counters` under its reason.
"""
from __future__ import annotations

import math
from collections import Counter, deque

import pynmea2

from navlib.angles import wrap_pi

from . import vehicle_records as vr

#: Longest sentence accepted, characters. NMEA 0183 allows 82; proprietary sentences run longer,
#: so only lines far past that (a stream without line ends) are dropped.
MAX_SENTENCE_CHARS = 256
#: One knot in m/s (1852 m per hour), and 1 km/h.
KNOT_MPS = 1852.0 / 3600.0
KMH_MPS = 1000.0 / 3600.0
#: Horizontal accuracy per unit HDOP, m (a typical single-frequency GNSS range error, 1 sigma):
#: ``eph_m = HDOP x NMEA_UERE_M``. The SITL writes HDOP = eph / this, so the round trip is exact.
NMEA_UERE_M = 2.0
#: Horizontal accuracy assumed while no GGA has given an HDOP, m.
NO_HDOP_EPH_M = 10.0
#: A sentence of a higher-priority source (RMC over GGA, HDT over HDG over HDM, MWV over VWR,
#: ROT over the heading's change, XDR heel over 0) counts as present for this long, s.
SOURCE_HOLD_S = 2.0
#: GGA quality indicator -> MAVLink GPS_FIX_TYPE (0 invalid, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK
#: float, 6 dead reckoning).
GGA_FIX_TYPE = {0: 0, 1: 3, 2: 4, 3: 3, 4: 6, 5: 5, 6: 0, 7: 0, 8: 0, 9: 4}
#: Fix type of an RMC with status A when no GGA says more (a 3D fix).
RMC_FIX_TYPE = 3
#: Rejected sentences kept, with their reason, for the run statistics (what went wrong).
RECENT_BAD_KEPT = 5
#: Sentences this decoder reads; any other well-formed sentence is counted as ``unsupported``.
SUPPORTED = ("RMC", "GGA", "VTG", "HDT", "HDG", "HDM", "XDR", "ROT", "MWV", "VWR")


def _num(text):
    """A field as a float; None when empty or not a number."""
    if text is None or text == "":
        return None
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _bounded_rate(rate):
    """A rate derived from two samples, within the records' bound (a sample's noise over a
    short interval must not cost the heading it travels with)."""
    return max(-vr.MAX_ANGULAR_RATE_RPS, min(vr.MAX_ANGULAR_RATE_RPS, rate))


class _Latest:
    """A value with the arrival time it was last set at."""

    __slots__ = ("value", "time_s")

    def __init__(self):
        self.value = None
        self.time_s = -math.inf

    def set(self, value, time_s):
        self.value, self.time_s = value, time_s

    def fresh(self, now_s, hold_s=SOURCE_HOLD_S):
        return self.value is not None and now_s - self.time_s <= hold_s


class NmeaDecoder:
    """Bytes of NMEA 0183 in, vehicle-link records out.

    Parameters
    ----------
    datagrams : bool
        True when each :meth:`feed` is one UDP datagram (whole sentences; a trailing fragment is
        a sentence cut short); False for a byte stream, where a partial line waits for the rest.

    Attributes
    ----------
    counters : collections.Counter
        ``sentences`` (lines seen), ``records`` (records produced), ``bad_checksum``,
        ``no_checksum``, ``unparsable`` (not a sentence pynmea2 can read), ``invalid`` (void
        status, empty or out-of-range fields), ``unsupported`` (well-formed, not read here),
        ``true_wind_ignored`` (MWV T), ``overlong`` (lines past ``MAX_SENTENCE_CHARS``), and one
        ``type:XXX`` count per sentence type read.
    recent_bad : collections.deque
        The last ``RECENT_BAD_KEPT`` rejected sentences as ``(reason, sentence)``.
    """

    def __init__(self, datagrams=False):
        self.datagrams = bool(datagrams)
        self.counters = Counter()
        self.recent_bad = deque(maxlen=RECENT_BAD_KEPT)
        self._line = ""
        self._partial = b""
        self._gga = _Latest()        # (fix_type, satellites, hdop)
        self._vtg = _Latest()        # (sog_mps, cog_rad)
        self._rmc = _Latest()        # time of the last valid RMC (GGA-only receivers otherwise)
        self._variation = _Latest()  # magnetic variation from RMC, rad, east positive
        self._heading_source = {}    # sentence type -> arrival time of its last heading
        self._heel = _Latest()       # rad
        self._heel_prev = None       # (time_s, heel) of an earlier heel sample, for the roll rate
        self._roll_rate = 0.0
        self._rot = _Latest()        # yaw rate from ROT, rad/s
        self._heading_prev = None    # (time_s, heading) for a yaw rate without ROT
        self._mwv = _Latest()        # arrival of the last apparent-wind MWV

    # --- framing ---------------------------------------------------------------------------------
    def feed(self, data: bytes, now_s: float) -> list:
        """Decode what arrived at ``now_s`` (caller's clock, s); returns the records, in order."""
        if not data:
            return []
        text = self._partial + data
        lines = text.split(b"\n")
        self._partial = lines.pop()
        if self.datagrams and self._partial.strip():
            lines.append(self._partial)           # a datagram ends its last sentence
            self._partial = b""
        if len(self._partial) > MAX_SENTENCE_CHARS:
            self._line = self._partial[:40].decode("ascii", errors="replace")
            self._bad("overlong")
            self._partial = b""
        out = []
        for raw in lines:
            line = raw.strip(b"\r\n\x00 ")
            if not line:
                continue
            self.counters["sentences"] += 1
            if len(line) > MAX_SENTENCE_CHARS:
                self._line = line[:40].decode("ascii", errors="replace")
                self._bad("overlong")
                continue
            rec = self.decode_sentence(line.decode("ascii", errors="replace"), now_s)
            if rec is not None:
                self.counters["records"] += 1
                out.append(rec)
        return out

    # --- one sentence ----------------------------------------------------------------------------
    def decode_sentence(self, line: str, now_s: float):
        """One sentence -> a record, or None (counted under its reason)."""
        self._line = line
        if not line.startswith(("$", "!")):
            return self._bad("unparsable")
        if "*" not in line:
            return self._bad("no_checksum")
        try:
            msg = pynmea2.parse(line, check=True)
        except pynmea2.ChecksumError:
            return self._bad("bad_checksum")
        except (pynmea2.ParseError, ValueError, TypeError, AttributeError):
            return self._bad("unparsable")
        kind = getattr(msg, "sentence_type", None)
        if kind not in SUPPORTED:
            self.counters["unsupported"] += 1
            return None
        self.counters[f"type:{kind}"] += 1
        try:
            return getattr(self, f"_on_{kind.lower()}")(msg, now_s)
        except (ValueError, TypeError, AttributeError, IndexError, vr.InvalidRecordError) as exc:
            return self._bad("invalid", str(exc))

    def _bad(self, reason, detail=""):
        self.counters[reason] += 1
        self.recent_bad.append((reason + (f" ({detail})" if detail else ""), self._line))
        return None

    def _invalid(self):
        return self._bad("invalid")

    # --- position ----------------------------------------------------------------------------
    def _gps_record(self, now_s, lat, lon, sog, cog, fix_type):
        gga = self._gga.value if self._gga.fresh(now_s) else None
        satellites = gga[1] if gga else 0
        eph = gga[2] * NMEA_UERE_M if gga and gga[2] is not None else NO_HDOP_EPH_M
        return vr.GpsRecord(now_s, lat, lon, sog, cog, sog * math.cos(cog), sog * math.sin(cog),
                            fix_type, min(max(int(satellites), 0), 255), eph)

    def _on_rmc(self, msg, now_s):
        mv = _num(msg.mag_variation)
        if mv is not None:
            self._variation.set(math.radians(mv) * (-1.0 if msg.mag_var_dir == "W" else 1.0),
                                now_s)
        if msg.status != "A" or not msg.lat or not msg.lon:
            self._rmc.set(True, now_s)
            return self._invalid()               # void fix: the GPS goes stale, as it should
        sog_kn, cog_deg = _num(msg.spd_over_grnd), _num(msg.true_course)
        if sog_kn is None:
            return self._invalid()
        self._rmc.set(True, now_s)
        gga = self._gga.value if self._gga.fresh(now_s) else None
        fix = gga[0] if gga and gga[0] >= vr.GPS_MIN_FIX_TYPE else RMC_FIX_TYPE
        return self._gps_record(now_s, msg.latitude, msg.longitude, sog_kn * KNOT_MPS,
                                wrap_pi(math.radians(cog_deg or 0.0)), fix)

    def _on_gga(self, msg, now_s):
        quality = int(_num(msg.gps_qual) or 0)
        fix = GGA_FIX_TYPE.get(quality, 0)
        self._gga.set((fix, int(_num(msg.num_sats) or 0), _num(msg.horizontal_dil)), now_s)
        if self._rmc.fresh(now_s):
            return None                          # RMC makes the record; GGA only qualifies it
        if fix < vr.GPS_MIN_FIX_TYPE or not msg.lat or not msg.lon:
            return self._invalid()
        vtg = self._vtg.value if self._vtg.fresh(now_s) else None
        if vtg is None:
            return None                          # no velocity yet: wait for a VTG
        return self._gps_record(now_s, msg.latitude, msg.longitude, vtg[0], vtg[1], fix)

    def _on_vtg(self, msg, now_s):
        kn, kmh = _num(msg.spd_over_grnd_kts), _num(msg.spd_over_grnd_kmph)
        sog = kn * KNOT_MPS if kn is not None else (kmh * KMH_MPS if kmh is not None else None)
        if sog is None or getattr(msg, "faa_mode", "") == "N":
            return self._invalid()
        self._vtg.set((sog, wrap_pi(math.radians(_num(msg.true_track) or 0.0))), now_s)
        return None

    # --- heading, heel, rate of turn -----------------------------------------------------------
    def _on_xdr(self, msg, now_s):
        for i in range(msg.num_transducers):
            t = msg.get_transducer(i)
            if t.type == "A" and t.units == "D" and t.id.upper() in ("ROLL", "HEEL"):
                heel = _num(t.value)
                if heel is None or abs(heel) > 180.0:
                    return self._invalid()
                heel = math.radians(heel)
                prev = self._heel_prev
                if prev is not None and now_s > prev[0] and now_s - prev[0] <= SOURCE_HOLD_S:
                    self._roll_rate = _bounded_rate((heel - prev[1]) / (now_s - prev[0]))
                if prev is None or now_s > prev[0]:
                    self._heel_prev = (now_s, heel)
                self._heel.set(heel, now_s)
        return None

    def _on_rot(self, msg, now_s):
        rate = _num(msg.rate_of_turn)
        if rate is None or msg.status == "V":
            return self._invalid()
        self._rot.set(math.radians(rate) / 60.0, now_s)     # deg/min -> rad/s
        return None

    def _on_hdt(self, msg, now_s):
        heading = _num(msg.heading)
        return self._attitude(now_s, "HDT", None if heading is None else math.radians(heading))

    def _on_hdg(self, msg, now_s):
        heading = _num(msg.heading)
        if heading is None:
            return self._invalid()
        dev, var = _num(msg.deviation), _num(msg.variation)
        if var is None:
            var_rad = self._variation.value if self._variation.fresh(now_s, math.inf) else None
            if var_rad is None:
                return self._invalid()           # no variation known: no true heading
        else:
            var_rad = math.radians(var) * (-1.0 if msg.var_dir == "W" else 1.0)
        dev_rad = math.radians(dev or 0.0) * (-1.0 if msg.dev_dir == "W" else 1.0)
        return self._attitude(now_s, "HDG", math.radians(heading) + dev_rad + var_rad)

    def _on_hdm(self, msg, now_s):
        heading = _num(msg.heading)
        if heading is None or not self._variation.fresh(now_s, math.inf):
            return self._invalid()
        return self._attitude(now_s, "HDM", math.radians(heading) + self._variation.value)

    def _attitude(self, now_s, source, heading):
        if heading is None:
            return self._invalid()
        for better in ("HDT", "HDG", "HDM"):
            if better == source:
                break
            if now_s - self._heading_source.get(better, -math.inf) <= SOURCE_HOLD_S:
                return None                      # a better heading source is talking
        self._heading_source[source] = now_s
        heading = wrap_pi(heading)
        heel = self._heel.value if self._heel.fresh(now_s) else 0.0
        roll_rate = self._roll_rate if self._heel.fresh(now_s) else 0.0
        if self._rot.fresh(now_s):
            yaw_rate = self._rot.value
        else:
            prev = self._heading_prev
            yaw_rate = (_bounded_rate(wrap_pi(heading - prev[1]) / (now_s - prev[0]))
                        if prev is not None and 0.0 < now_s - prev[0] <= SOURCE_HOLD_S else 0.0)
        if self._heading_prev is None or now_s > self._heading_prev[0]:
            self._heading_prev = (now_s, heading)
        return vr.AttitudeRecord(now_s, heel, heading, roll_rate, yaw_rate)

    # --- apparent wind ---------------------------------------------------------------------------
    def _on_mwv(self, msg, now_s):
        if msg.reference == "T":
            self.counters["true_wind_ignored"] += 1
            return None
        angle, speed = _num(msg.wind_angle), _num(msg.wind_speed)
        scale = {"M": 1.0, "N": KNOT_MPS, "K": KMH_MPS}.get(msg.wind_speed_units)
        if msg.reference != "R" or msg.status != "A" or angle is None or speed is None \
                or scale is None:
            return self._invalid()
        self._mwv.set(True, now_s)
        return vr.ApparentWindRecord(now_s, speed * scale, wrap_pi(math.radians(angle)))

    def _on_vwr(self, msg, now_s):
        if self._mwv.fresh(now_s):
            return None                          # MWV R is the source; VWR only stands in
        angle = _num(msg.deg_r)
        kn, ms, kmh = _num(msg.wind_speed_kn), _num(msg.wind_speed_ms), _num(msg.wind_speed_km)
        speed = ms if ms is not None else (kn * KNOT_MPS if kn is not None else
                                           (kmh * KMH_MPS if kmh is not None else None))
        if angle is None or speed is None or msg.l_r not in ("L", "R") or not 0 <= angle <= 180:
            return self._invalid()
        sign = 1.0 if msg.l_r == "R" else -1.0    # R: wind on the starboard bow, FROM positive
        return vr.ApparentWindRecord(now_s, speed, wrap_pi(sign * math.radians(angle)))

    def stats(self) -> dict:
        """The counters as a plain dict (run statistics)."""
        return {**dict(sorted(self.counters.items())),
                "recent_bad": [list(x) for x in self.recent_bad]}

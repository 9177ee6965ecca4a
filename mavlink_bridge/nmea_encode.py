"""Vehicle-link records -> NMEA 0183 sentences, the instruments' side (the SITL's
``--nmea-out``; docs/real-boat.md#nmea-0183-sentences).

One measurement becomes the sentences a marine instrument sends for it, built and checksummed by
pynmea2:

- a GNSS fix (``GpsRecord``): ``$GPGGA``, ``$GPRMC``, ``$GPVTG``;
- a compass sample (``AttitudeRecord``): ``$IIXDR`` (heel, transducer ``ROLL``, degrees, + =
  heeled to starboard), ``$IIROT`` (rate of turn, deg/min, + = turning to starboard) and
  ``$HEHDT`` (true heading) last, so that a receiver has the heel and rate when the heading
  arrives;
- an anemometer sample (``ApparentWindRecord``): ``$WIMWV`` (reference R, m/s) and ``$WIVWR``.

Resolution is finer than most instruments give (latitude and longitude to 1e-6 minute, 2 mm;
angles to 0.01 deg; speeds to 0.001 kn or 0.01 m/s), so the link adds little beyond the sensor
models' own noise. The UTC time of RMC and GGA is ``utc_start`` plus the record's time.
"""
from __future__ import annotations

import datetime
import math

import pynmea2

from . import vehicle_records as vr
from .nmea_decode import KNOT_MPS, KMH_MPS, NMEA_UERE_M

#: MAVLink GPS_FIX_TYPE -> GGA quality indicator (0 invalid, 1 GPS, 2 DGPS, 4 RTK fixed,
#: 5 RTK float).
FIX_TYPE_GGA = {0: 0, 1: 0, 2: 1, 3: 1, 4: 2, 5: 5, 6: 4, 7: 1, 8: 2}


def _latlon(value, positive, negative, degree_digits):
    hemisphere = positive if value >= 0 else negative
    value = abs(value)
    degrees = int(value)
    minutes = (value - degrees) * 60.0
    if round(minutes, 6) >= 60.0:
        degrees, minutes = degrees + 1, 0.0
    return f"{degrees:0{degree_digits}d}{minutes:09.6f}", hemisphere


def _utc(utc_start, time_s):
    when = utc_start + datetime.timedelta(seconds=time_s)
    return when.strftime("%H%M%S.") + f"{when.microsecond // 10000:02d}", when.strftime("%d%m%y")


def _sentence(cls, talker, fields):
    return str(cls(talker, cls.__name__, tuple(fields))) + "\r\n"


def gps_sentences(rec: vr.GpsRecord, utc_start: datetime.datetime) -> list[str]:
    """GGA, RMC and VTG of one fix."""
    hhmmss, ddmmyy = _utc(utc_start, rec.time_s)
    lat, ns = _latlon(rec.lat_deg, "N", "S", 2)
    lon, ew = _latlon(rec.lon_deg, "E", "W", 3)
    valid = rec.fix_type >= vr.GPS_MIN_FIX_TYPE
    sog_kn = rec.sog_mps / KNOT_MPS
    cog = math.degrees(math.atan2(rec.vel_east_mps, rec.vel_north_mps)) % 360.0
    mode = "D" if rec.fix_type >= 4 else ("A" if valid else "N")
    hdop = rec.eph_m / NMEA_UERE_M
    return [   # GGA first: the receiver qualifies the RMC that follows with it
        _sentence(pynmea2.GGA, "GP", (hhmmss, lat, ns, lon, ew,
                                      str(FIX_TYPE_GGA.get(rec.fix_type, 0)),
                                      f"{rec.satellites:02d}", f"{hdop:.2f}", "0.0", "M",
                                      "0.0", "M", "", "")),
        _sentence(pynmea2.RMC, "GP", (hhmmss, "A" if valid else "V", lat, ns, lon, ew,
                                      f"{sog_kn:.3f}", f"{cog:.2f}", ddmmyy, "", "", mode)),
        _sentence(pynmea2.VTG, "GP", (f"{cog:.2f}", "T", "", "M", f"{sog_kn:.3f}", "N",
                                      f"{rec.sog_mps / KMH_MPS:.3f}", "K", mode)),
    ]


def attitude_sentences(rec: vr.AttitudeRecord) -> list[str]:
    """XDR (heel), ROT and HDT of one compass sample."""
    heading = math.degrees(rec.heading_rad) % 360.0
    return [
        _sentence(pynmea2.XDR, "II", ("A", f"{math.degrees(rec.roll_rad):.2f}", "D", "ROLL")),
        _sentence(pynmea2.ROT, "II", (f"{math.degrees(rec.yaw_rate_rps) * 60.0:.2f}", "A")),
        _sentence(pynmea2.HDT, "HE", (f"{heading:.2f}", "T")),
    ]


def wind_sentences(rec: vr.ApparentWindRecord) -> list[str]:
    """MWV (relative) and VWR of one anemometer sample."""
    angle = math.degrees(rec.angle_rad)
    side = "R" if angle >= 0 else "L"
    return [
        _sentence(pynmea2.MWV, "WI", (f"{angle % 360.0:.2f}", "R", f"{rec.speed_mps:.2f}", "M",
                                      "A")),
        _sentence(pynmea2.VWR, "WI", (f"{abs(angle):.2f}", side,
                                      f"{rec.speed_mps / KNOT_MPS:.2f}", "N",
                                      f"{rec.speed_mps:.2f}", "M",
                                      f"{rec.speed_mps / KMH_MPS:.2f}", "K")),
    ]


def sentences(rec, utc_start: datetime.datetime) -> list[str]:
    """The NMEA sentences of one measurement record (empty for any other record)."""
    if isinstance(rec, vr.GpsRecord):
        return gps_sentences(rec, utc_start)
    if isinstance(rec, vr.AttitudeRecord):
        return attitude_sentences(rec)
    if isinstance(rec, vr.ApparentWindRecord):
        return wind_sentences(rec)
    return []

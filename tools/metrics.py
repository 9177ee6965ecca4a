"""Run metrics: the paper's Eq. (53) and per-leg path-following figures.

Eq. (53) as paper-notes note 12 reads it, over the window t in [t_start, t_end]:

- MAS = mean |u(t) - u_m|, m/s. u_m is the set speed for a controller that regulates speed (the
  paper's controller) and the window's mean speed for one that does not (the baseline).
- MAR = mean |phi(t)|, deg.
- MAI = mean |delta_i(t)|, deg, for the rudder and the sail (the commanded rudder angle and the
  controller's commanded boom angle).
- MTV = mean |delta_i(t + 1 s) - delta_i(t)|, deg: "t + 1" in the paper is one second later, so MTV
  is computed with a one-second step, whatever the sample rate.

All means are time averages by the trapezoidal rule on the recorded samples.
"""
from __future__ import annotations

import math

import numpy as np

_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # numpy 2 renamed trapz


def _window(t, t_start, t_end):
    t = np.asarray(t, dtype=float)
    end = t[-1] if t_end is None else min(t_end, t[-1])
    return (t >= t_start) & (t <= end)


def _time_mean(t, values):
    if len(t) < 2:
        return float(np.mean(values)) if len(values) else float("nan")
    return float(_trapezoid(values, t) / (t[-1] - t[0]))


def eq53_metrics(t, surge, heel, rudder, sail, t_start=65.0, t_end=None, u_m=None):
    """Eq. (53) metrics.

    Parameters
    ----------
    t : array_like
        Sample times, s, increasing.
    surge : array_like
        u, m/s.
    heel : array_like
        phi, rad.
    rudder, sail : array_like
        Commanded rudder angle and commanded sail (boom) angle, rad.
    t_start, t_end : float
        Window, s (t_end None: to the end of the record).
    u_m : float or None
        Reference speed for MAS, m/s; None uses the window's mean speed.

    Returns
    -------
    dict
        ``MAS`` (m/s), ``MAR``, ``MAI_rudder``, ``MAI_sail``, ``MTV_rudder``, ``MTV_sail`` (deg),
        ``u_m`` (m/s) and the window actually used.
    """
    t = np.asarray(t, dtype=float)
    w = _window(t, t_start, t_end)
    if w.sum() < 2:
        nan = float("nan")
        return {"MAS": nan, "MAR": nan, "MAI_rudder": nan, "MAI_sail": nan, "MTV_rudder": nan,
                "MTV_sail": nan, "u_m": nan, "window_s": [t_start, t_end]}
    tw = t[w]
    u = np.asarray(surge, float)[w]
    if u_m is None:
        u_m = _time_mean(tw, u)
    deg = 180.0 / math.pi
    out = {
        "MAS": _time_mean(tw, np.abs(u - u_m)),
        "MAR": _time_mean(tw, np.abs(np.asarray(heel, float)[w])) * deg,
        "MAI_rudder": _time_mean(tw, np.abs(np.asarray(rudder, float)[w])) * deg,
        "MAI_sail": _time_mean(tw, np.abs(np.asarray(sail, float)[w])) * deg,
    }
    for key, series in (("MTV_rudder", rudder), ("MTV_sail", sail)):
        s = np.asarray(series, float)
        # delta(t + 1 s) by interpolation on the full record, so the step is exactly one second.
        ahead = tw + 1.0
        ok = ahead <= t[-1]
        if ok.sum() < 2:
            out[key] = float("nan")
            continue
        later = np.interp(ahead[ok], t, s)
        out[key] = _time_mean(tw[ok], np.abs(later - s[w][ok])) * deg
    out["u_m"] = float(u_m)
    out["window_s"] = [float(tw[0]), float(tw[-1])]
    return out


def cross_track_error(north, east, start, end):
    """Signed cross-track error of points from the segment start->end (Eq. 14), m.

    Positive when the point is to starboard of the path direction.
    """
    dn, de = end[0] - start[0], end[1] - start[1]
    psi_r = math.atan2(de, dn)
    return (-math.sin(psi_r) * (np.asarray(north) - start[0])
            + math.cos(psi_r) * (np.asarray(east) - start[1]))


def leg_metrics(t, north, east, leg, zone, waypoints, events_by_leg, converge_m=5.0,
                join_track_deg=45.0):
    """Per-leg figures.

    Parameters
    ----------
    t, north, east : array_like
        Time, s, and TRUE position, m.
    leg : array_like of int
        The guidance's leg index at each sample (leg i runs from waypoint i to i + 1).
    zone : sequence of str
        The guidance zone at each sample.
    waypoints : list of (north, east)
    events_by_leg : dict
        leg -> {"tacks": n, "gybes": n}.
    converge_m, join_track_deg : float
        The RMS and maximum count from the first time the boat has joined the leg: |y_e| <
        converge_m, m, with its track over ground within join_track_deg, deg, of the leg's
        direction (a boat crossing the line in a turn has not joined it).

    Returns
    -------
    list of dict
        One per leg sailed: ``from``, ``to``, ``mode_fraction``, ``xte_rms_m``, ``xte_max_m``,
        ``xte_rms_crosswind_m`` (the RMS over the joined samples the guidance sailed as a
        crosswind leg, NaN if none), ``tacks``, ``gybes``, ``duration_s``.
    """
    t = np.asarray(t, float)
    leg = np.asarray(leg)
    zone = np.asarray(zone)
    north, east = np.asarray(north, float), np.asarray(east, float)
    track = (np.arctan2(np.gradient(east, t), np.gradient(north, t)) if len(t) > 1
             else np.zeros_like(t))
    legs = []
    for i in range(len(waypoints) - 1):
        m = leg == i
        if not m.any():
            continue
        ye = cross_track_error(north[m], east[m], waypoints[i], waypoints[i + 1])
        dn, de = waypoints[i + 1][0] - waypoints[i][0], waypoints[i + 1][1] - waypoints[i][1]
        along = np.abs(np.angle(np.exp(1j * (track[m] - math.atan2(de, dn)))))
        inside = np.nonzero((np.abs(ye) < converge_m)
                            & (along < math.radians(join_track_deg)))[0]
        z = zone[m]
        rms_cross = float("nan")
        if len(inside):
            ye_c = ye[inside[0]:]
            rms = float(np.sqrt(np.mean(ye_c ** 2)))
            mx = float(np.max(np.abs(ye_c)))
            cross = ye_c[z[inside[0]:] == "crosswind"]
            if len(cross):
                rms_cross = float(np.sqrt(np.mean(cross ** 2)))
        else:
            rms = mx = float("nan")
        frac = {k: float(np.mean(z == k)) for k in ("crosswind", "upwind", "downwind")}
        ev = events_by_leg.get(i, {})
        legs.append({"from": i, "to": i + 1, "from_ne": list(waypoints[i]),
                     "to_ne": list(waypoints[i + 1]), "mode_fraction": frac, "xte_rms_m": rms,
                     "xte_rms_crosswind_m": rms_cross,
                     "xte_max_m": mx, "xte_max_whole_leg_m": float(np.max(np.abs(ye))),
                     "tacks": int(ev.get("tacks", 0)), "gybes": int(ev.get("gybes", 0)),
                     "duration_s": float(t[m][-1] - t[m][0])})
    return legs

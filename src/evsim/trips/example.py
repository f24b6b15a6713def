"""The example route shipped with evsim: made by the project, with its elevation.

The road is invented: a 16 km drive out of a small town, over two hills and through a village,
placed in rolling country of the Swiss plateau (around 46.9° N, 7.4° E) so that its coordinates
and heights look like those of a real trip. Nothing in it was traced from a map. Everything is
generated here, deterministically:

- :func:`example_truth` — the clean trip: the path (straights and arcs), the elevation profile
  (three smooth hills, 230 m of climbing), and the speeds of the stop model of
  :mod:`evsim.trips.plan` with town, country and village speed limits and four stops;
- :func:`example_fixes` — the same trip as a phone would log it at 1 Hz: horizontal noise (white,
  σ = 2 m per axis, plus a slowly wandering error, σ = 2.5 m with a 30 s correlation time),
  vertical noise (white σ = 3 m plus σ = 4 m wandering with 120 s), five multipath jumps of
  40–80 m, 2 % of the fixes missing, and two clock gaps (20 s while driving, 60 s while stopped).

``python -m evsim.trips.example DIR`` writes the two shipped files, ``example_route.gpx`` (the
logged trip, from :func:`example_fixes` with seed 2026) and ``example_route_planned.gpx`` (the
road as a planner exports it: route points every 25 m with their elevation, no times).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from evsim.trips.geo import from_local_m
from evsim.trips.plan import StopModel, plan_speed
from evsim.units import KMH_MPS

ORIGIN = (46.93, 7.38)  # lat, lon [deg] of the start (invented road, real-looking place)
START_TIME = _dt.datetime(2026, 5, 16, 7, 30, 0, tzinfo=_dt.UTC)
SEED = 2026

#: legs of the path: (length [m], curvature [1/m]; + turns left)
_LEGS = [(900, 0.0), (120, 1 / 60), (1500, 0.0), (400, -1 / 400), (2200, 0.0), (300, 1 / 250),
         (1800, 0.0), (200, -1 / 100), (1200, 0.0), (500, 1 / 500), (2400, 0.0), (150, -1 / 80),
         (1600, 0.0), (600, 1 / 700), (1730, 0.0)]

#: the stop model the example is driven with (town 50, country 80, village 50, country 90 km/h)
EXAMPLE_STOPS = StopModel(
    cruise_speed_mps=80 * KMH_MPS,
    speed_limits=((0.0, 50 * KMH_MPS), (1800.0, 80 * KMH_MPS), (8600.0, 50 * KMH_MPS),
                  (10200.0, 90 * KMH_MPS), (14800.0, 50 * KMH_MPS)),
    stops_m=(600.0, 1500.0, 9300.0, 15200.0), stop_dwell_s=25.0)


def _path(length_m: float, step_m: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance [m], east [m] and north [m] of the path, every ``step_m``."""
    kappa = np.concatenate([np.full(int(n / step_m), k) for n, k in _LEGS])
    heading = np.radians(35.0) + np.concatenate([[0.0], np.cumsum(kappa * step_m)])
    s = np.arange(heading.size) * step_m
    east = np.concatenate([[0.0], np.cumsum(np.cos(heading[:-1]) * step_m)])
    north = np.concatenate([[0.0], np.cumsum(np.sin(heading[:-1]) * step_m)])
    keep = s <= length_m
    return s[keep], east[keep], north[keep]


def elevation_of(s_m: np.ndarray) -> np.ndarray:
    """True elevation [m] at distance ``s_m`` [m] along the example road."""
    s = np.asarray(s_m, dtype=float)
    return (545.0 + 80.0 * np.exp(-((s - 4000.0) / 1200.0) ** 2)
            + 120.0 * np.exp(-((s - 10500.0) / 1800.0) ** 2)
            - 30.0 * np.exp(-((s - 14200.0) / 800.0) ** 2) + 0.0015 * s)


@dataclass(frozen=True)
class ExampleTruth:
    """The clean example trip on a 1 s grid."""

    time_s: np.ndarray
    speed_mps: np.ndarray
    distance_m: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    elevation_m: np.ndarray
    path_distance_m: np.ndarray
    path_east_m: np.ndarray
    path_north_m: np.ndarray

    @property
    def climb_m(self) -> float:
        """True total climb [m] of the road."""
        d = np.diff(elevation_of(self.path_distance_m))
        return float(d[d > 0].sum())

    def grade_frac(self) -> np.ndarray:
        """True grade [-] of the step ending at each sample (sample 0 repeats step 1)."""
        h = elevation_of(self.distance_m)
        ds = np.diff(self.distance_m)
        slope = np.gradient(elevation_of(self.path_distance_m), self.path_distance_m)
        mid = 0.5 * (self.distance_m[1:] + self.distance_m[:-1])
        g = np.interp(mid, self.path_distance_m, slope)
        moving = ds > 1e-6
        g[moving] = np.diff(h)[moving] / ds[moving]
        return np.concatenate([g[:1], g])

    def to_cycle(self):
        """The clean trip as a drive cycle."""
        from evsim.cycles import DriveCycle

        return DriveCycle("example-route-clean", self.time_s, self.speed_mps, self.grade_frac(),
                          source="evsim.trips.example")


def example_truth(length_m: float = 16000.0) -> ExampleTruth:
    """The clean example trip (module docstring)."""
    s, east, north = _path(length_m)
    t, v, d, _ = plan_speed(s[-1], EXAMPLE_STOPS, east, north, s, 1.0)
    dist = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    dist *= s[-1] / dist[-1]
    e = np.interp(dist, s, east)
    n = np.interp(dist, s, north)
    lat, lon = from_local_m(e, n, ORIGIN)
    return ExampleTruth(t, v, dist, lat, lon, elevation_of(dist), s, east, north)


def _gauss_markov(rng: np.random.Generator, n: int, sigma: float, tau_s: float) -> np.ndarray:
    """A first-order Gauss-Markov sequence at 1 s: stationary, std ``sigma``, correlation time
    ``tau_s``."""
    phi = np.exp(-1.0 / tau_s)
    w = rng.normal(0.0, sigma * np.sqrt(1.0 - phi * phi), n)
    x = np.empty(n)
    x[0] = rng.normal(0.0, sigma)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + w[i]
    return x


def example_fixes(seed: int = SEED, truth: ExampleTruth | None = None,
                  horizontal_sigma_m: float = 2.0, vertical_sigma_m: float = 3.0,
                  outliers: bool = True, gaps: bool = True):
    """The example trip as logged: a :class:`~evsim.trips.track.Track` with GPS noise."""
    from evsim.trips.geo import to_local_m
    from evsim.trips.track import Track

    tr = example_truth() if truth is None else truth
    rng = np.random.default_rng(seed)
    n = tr.time_s.size
    east, north = to_local_m(tr.lat_deg, tr.lon_deg, ORIGIN)
    east = (east + rng.normal(0, horizontal_sigma_m, n)
            + _gauss_markov(rng, n, 1.25 * horizontal_sigma_m, 30.0))
    north = (north + rng.normal(0, horizontal_sigma_m, n)
             + _gauss_markov(rng, n, 1.25 * horizontal_sigma_m, 30.0))
    ele = (tr.elevation_m + rng.normal(0, vertical_sigma_m, n)
           + _gauss_markov(rng, n, 4.0 / 3.0 * vertical_sigma_m, 120.0))
    keep = rng.random(n) > 0.02
    keep[[0, -1]] = True
    if outliers:
        for i in rng.choice(np.arange(50, n - 50), 5, replace=False):
            ang = rng.uniform(0, 2 * np.pi)
            r = rng.uniform(40.0, 80.0)
            east[i] += r * np.cos(ang)
            north[i] += r * np.sin(ang)
    if gaps:
        moving = np.flatnonzero(tr.speed_mps > 15.0)
        a = int(moving[moving.size // 2])
        keep[a:a + 20] = False
        # the stop at 9.3 km: the receiver sleeps through most of it
        still = np.flatnonzero((tr.speed_mps == 0) & (tr.distance_m > 9000)
                               & (tr.distance_m < 9600))
        if still.size > 22:
            keep[still[1]:still[1] + 20] = False
    lat, lon = from_local_m(east, north, ORIGIN)
    return Track(name="example_route", source="evsim.trips.example", time_s=tr.time_s[keep],
                 lat_deg=lat[keep], lon_deg=lon[keep], elevation_m=ele[keep])


def _elevation(h: Any) -> float | None:
    """A fix's elevation for GPX [m, 0.1 m], or None for a track without elevations."""
    return None if h is None else round(float(h), 1)


def write_gpx(track, path: str | Path, planned: bool = False) -> Path:
    """Write a track as GPX 1.1: a ``<trk>`` with times, or (``planned``) a ``<rte>``."""
    import gpxpy.gpx

    gpx = gpxpy.gpx.GPX()
    gpx.creator = "evsim (evsim.trips.example)"
    pts = zip(track.lat_deg, track.lon_deg,
              track.elevation_m if track.elevation_m is not None else [None] * track.n_fixes,
              track.time_s if track.time_s is not None else [None] * track.n_fixes,
              strict=True)
    if planned:
        rte = gpxpy.gpx.GPXRoute(name=track.name)
        gpx.routes.append(rte)
        for la, lo, h, _ in pts:
            rte.points.append(gpxpy.gpx.GPXRoutePoint(round(float(la), 7), round(float(lo), 7),
                                                      elevation=_elevation(h)))
    else:
        trk = gpxpy.gpx.GPXTrack(name=track.name)
        seg = gpxpy.gpx.GPXTrackSegment()
        trk.segments.append(seg)
        gpx.tracks.append(trk)
        for la, lo, h, t in pts:
            seg.points.append(gpxpy.gpx.GPXTrackPoint(
                round(float(la), 7), round(float(lo), 7), elevation=_elevation(h),
                time=None if t is None else START_TIME + _dt.timedelta(seconds=float(t))))
    path = Path(path)
    path.write_text(gpx.to_xml(version="1.1"), encoding="utf-8")
    return path


def planned_track():
    """The example road as a planner exports it: points every 25 m, elevation, no times."""
    from evsim.trips.track import Track

    tr = example_truth()
    s = np.arange(0.0, tr.path_distance_m[-1], 25.0)
    s = np.append(s, tr.path_distance_m[-1])
    e = np.interp(s, tr.path_distance_m, tr.path_east_m)
    n = np.interp(s, tr.path_distance_m, tr.path_north_m)
    lat, lon = from_local_m(e, n, ORIGIN)
    return Track(name="example_route_planned", source="evsim.trips.example", time_s=None,
                 lat_deg=lat, lon_deg=lon, elevation_m=elevation_of(s))


def example_path(planned: bool = False) -> Path:
    """Path of a shipped example file (the logged trip, or the planned route)."""
    name = "example_route_planned.gpx" if planned else "example_route.gpx"
    return Path(str(resources.files("evsim") / "trips" / "data" / name))


if __name__ == "__main__":  # pragma: no cover - writes the shipped files
    import sys

    out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    write_gpx(example_fixes(), out / "example_route.gpx")
    write_gpx(planned_track(), out / "example_route_planned.gpx", planned=True)

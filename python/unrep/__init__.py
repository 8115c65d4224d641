"""unrep in Python: the same Rust as the ``unrep`` CLI, in this process.

>>> import unrep
>>> s = unrep.Scenario.load("config/scenarios/unrep-full.toml")
>>> r = unrep.run(s.with_(station__sep_lat_ft=150.0))
>>> r.summary["rms_lat_err_ft"], r.state_hash
>>> r.series("receiver")["plant.x_north_ft"]       # numpy, one value a step

Units are in the names (``_ft``, ``_fps``, ``_deg``, ``_rad``, ``_s``), as
docs/protocol.md states them. docs/python.md has the whole API.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Optional, Tuple

import numpy as np

from . import _unrep
from ._unrep import ControllerError, Scenario, ScenarioError, __version__
from ._unrep import Run as _Run
from ._unrep import read_log as _read_log
from ._unrep import run as _run

__all__ = [
    "Scenario",
    "ScenarioError",
    "ControllerError",
    "Run",
    "Log",
    "Table",
    "run",
    "read_log",
    "campaign",
    "sweep",
    "envelope",
    "derive",
    "maneuver",
    "__version__",
]


class Run:
    """One run in process: its summary, state hash and every step's series."""

    def __init__(self, raw: _Run) -> None:
        self._raw = raw
        self._summary: Optional[Dict[str, Any]] = None

    @property
    def summary(self) -> Dict[str, Any]:
        """What summary.json holds for this run (no process or wall-time keys)."""
        if self._summary is None:
            self._summary = json.loads(self._raw.summary_json)
        return self._summary

    @property
    def state_hash(self) -> str:
        """SHA-256 over every output's bits: equal to the CLI's and a zenoh run's."""
        return self._raw.state_hash

    @property
    def ships(self) -> list:
        """Every ship's name, in the run's order."""
        return list(self._raw.ships)

    def series(self, ship: Optional[str] = None) -> Dict[str, np.ndarray]:
        """Ship ``ship``'s outputs, one value a step: ``t_s`` [s], then
        ``<node>.<field>`` for every number of its plant, disturbance,
        sensor and controller messages (``plant.x_north_ft``,
        ``plant.heading_rad``, ``plant.rudder_deg``, ``sensor.sep_lat_ft``,
        ``controller.rudder_cmd_deg``, ...). ``ship`` defaults to the first
        ship that is not the control ship."""
        if ship is None:
            ship = self._first_receiver()
        return dict(self._raw.columns(ship))

    def to_pandas(self, ship: Optional[str] = None):
        """``series(ship)`` as a pandas DataFrame indexed by ``t_s``."""
        import pandas as pd

        return pd.DataFrame(self.series(ship)).set_index("t_s")

    def _first_receiver(self) -> str:
        control = [x["name"] for x in self.summary["ships"] if x.get("role") == "control"]
        for name in self.ships:
            if name not in control:
                return name
        return self.ships[0]

    def __repr__(self) -> str:
        return f"Run({self.summary['scenario']!r}, state_hash={self.state_hash[:16]}...)"


def run(
    scenario: Scenario,
    seed: Optional[int] = None,
    profile: Optional[str] = None,
    controller: Any = None,
    ship: Optional[str] = None,
) -> Run:
    """Runs ``scenario`` in this process, with ``seed`` and ``profile``
    (``"thesis-1996"`` or ``"corrected"``) in place of its own when given.
    The GIL is released while Rust runs. Bad input raises ScenarioError.

    ``controller`` steers ``ship`` (by default every ship whose controller
    is ``external``, else every receiver and lifeguard) with the contract
    of the external controller node (docs/protocol.md): an object whose
    ``step(time, measurement)`` gets the step's stamp
    (``{"step": k, "t_ns": ...}``) and the sensor's Measurement as dicts
    and returns the Command as a dict (``time``, ``rudder_cmd_deg``,
    ``torque_cmd_lbf_ft``, ``speed_cmd_kn``, ``heading_cmd_rad``,
    ``phase``), or a factory called with the resolved scenario (the dict an
    external node's start message carries) that returns such an object, one
    per ship. The same controller in process and as an external process
    over zenoh gives the same state hash. An exception in it raises
    ControllerError naming the ship, the step and the simulated time, with
    the exception as its ``__cause__``."""
    return Run(_run(scenario, seed=seed, profile=profile, controller=controller, ship=ship))


class Log:
    """A run.mcap read into arrays: ``log[topic]`` is a dict of numpy arrays
    (``log_time_s`` [s], ``sequence`` (the step), then every numeric field,
    nested names joined by ``.``); ``log.texts[topic]`` holds the text
    fields (``phase``, NMEA sentences, ...)."""

    def __init__(self, channels: Dict[str, Tuple[dict, dict]], truncated: bool) -> None:
        self.channels = {t: {k: v for k, v in c.items()} for t, (c, _) in channels.items()}
        self.texts = {t: {k: np.array(v, dtype=object) for k, v in x.items()} for t, (_, x) in channels.items()}
        self.truncated = truncated

    def __getitem__(self, topic: str) -> Dict[str, np.ndarray]:
        return self.channels[topic]

    def __contains__(self, topic: str) -> bool:
        return topic in self.channels

    def topics(self) -> list:
        return sorted(self.channels)

    def __repr__(self) -> str:
        cut = ", truncated" if self.truncated else ""
        return f"Log({len(self.channels)} channels{cut})"


def read_log(path: str) -> Log:
    """Every channel of the MCAP log at ``path`` (any schema version the
    project has written: fields are read by name), as arrays. A log cut
    short by a killed recorder is read up to where it ends
    (``Log.truncated``)."""
    return Log(*_read_log(path))


def _flat(d: Dict[str, Any], prefix: str = "") -> Dict[str, Any]:
    """A record's scalar fields, nested names joined by ``.`` (lists left out)."""
    out: Dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        elif not isinstance(v, list):
            out[key] = v
    return out


def _structured(records: list) -> np.ndarray:
    """Records (dicts) as a numpy structured array: numbers as float64 (a
    missing one NaN; whole numbers as int64 when none is missing), text as
    unicode, booleans as bool."""
    flat = [_flat(r) for r in records]
    names: list = []
    for r in flat:
        names.extend(k for k in r if k not in names)
    cols, dtype = [], []
    for k in names:
        vals = [r.get(k) for r in flat]
        present = [v for v in vals if v is not None]
        if present and all(isinstance(v, bool) for v in present) and len(present) == len(vals):
            cols.append(vals)
            dtype.append((k, "?"))
        elif present and all(isinstance(v, str) for v in present):
            cols.append(["" if v is None else v for v in vals])
            dtype.append((k, f"U{max(1, max(len(v) for v in present))}"))
        elif all(isinstance(v, int) and not isinstance(v, bool) for v in present) and len(present) == len(vals) and present:
            cols.append(vals)
            dtype.append((k, "i8"))
        else:
            cols.append([np.nan if v is None else float(v) for v in vals])
            dtype.append((k, "f8"))
    return np.array(list(zip(*cols)) if cols else [], dtype=dtype)


class Table:
    """A study's result: ``data`` is what the CLI writes (campaign.json,
    sweep.json, envelope.json), ``rows`` its rows as a numpy structured
    array (``to_pandas()`` for a DataFrame)."""

    def __init__(self, data: Dict[str, Any], records: list) -> None:
        self.data = data
        self.rows = _structured(records)

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame.from_records(self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        return f"Table({len(self.rows)} rows: {', '.join(self.rows.dtype.names or ())})"


def _progress(progress: Any, desc: str):
    """(callback, close): ``progress`` True draws a tqdm bar where tqdm is
    installed, a callable is called as ``progress(done, total)``."""
    if callable(progress):
        return progress, lambda: None
    if not progress:
        return None, lambda: None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None, lambda: None
    bar = None

    def tick(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, desc=desc)
        bar.update(done - bar.n)

    return tick, lambda: bar is not None and bar.close()


def _seeds(seeds: Any) -> list:
    return [int(x) for x in seeds]


def _name(controller: Any) -> str:
    """A Python controller's name in a table: its factory's."""
    return getattr(controller, "__name__", type(controller).__name__)


def _python_runs(scenario: Scenario, controller: Any, seeds: list) -> list:
    """A Python controller's campaign runs: one in-process run a seed (one
    at a time: its calls hold the GIL), with the figures a built-in
    controller's runs have."""
    name = _name(controller)
    keys = [
        "time_to_station_s",
        "rms_lat_err_ft",
        "rms_long_err_ft",
        "min_lat_sep_alongside_ft",
        "max_rudder_deg",
        "rms_rudder_rate_deg_s",
    ]
    runs = []
    for seed in seeds:
        s = run(scenario, seed=seed, controller=controller).summary
        runs.append({"controller": name, "seed": seed, **{k: s[k] for k in keys}})
    return runs


def campaign(
    scenario: Scenario,
    controllers: Any = ("conning-officer", "station-keeper"),
    seeds: Any = range(1, 11),
    progress: Any = True,
) -> Table:
    """``unrep campaign``: every controller with every seed, in process on
    every core. ``rows``: one per run (``controller``, ``seed``,
    ``time_to_station_s``, ``rms_lat_err_ft``, ...); ``data["rows"]``: the
    per-controller aggregates, as campaign.json has them. A controller may
    be a Python one (a factory, as :func:`run` takes it): its runs follow
    the built-in ones', one at a time, named by the factory
    (``data["python"]``)."""
    seeds = _seeds(seeds)
    names = [c for c in controllers if isinstance(c, str)]
    plugged = [c for c in controllers if not isinstance(c, str)]
    tick, close = _progress(progress, "campaign")
    try:
        data = json.loads(_unrep.campaign(scenario, names, seeds, progress=tick)) if names else {"runs": [], "rows": []}
    finally:
        close()
    if plugged:
        data["python"] = [r for c in plugged for r in _python_runs(scenario, c, seeds)]
    return Table(data, data["runs"] + data.get("python", []))


def sweep(
    scenario: Scenario,
    vary: Any,
    controllers: Any = ("conning-officer",),
    seeds: Any = range(1, 4),
    progress: Any = True,
) -> Table:
    """``unrep sweep``: every combination of the ``vary`` specs (a str or a
    list of them, ``KEY=A..B[:N]``: ``"station.sep_lat_ft=100..180:5"``,
    ``"appendage[kind=rudder].profile_area_ft2=60%..140%:5"``), each
    variant's handling trials and every
    controller over the seeds. ``rows``: one per (variant, controller),
    the varied values as ``values.<key>``. A controller may be a Python
    one (a factory, as :func:`run` takes it): its runs follow the built-in
    ones', one at a time, its outcome last in each variant's, named by the
    factory."""
    vary = [vary] if isinstance(vary, str) else list(vary)
    names = [c for c in controllers if isinstance(c, str)]
    plugged = [(_name(c), c) for c in controllers if not isinstance(c, str)]
    tick, close = _progress(progress, "sweep")
    try:
        data = json.loads(_unrep.sweep(scenario, vary, names, _seeds(seeds), plugged=plugged, progress=tick))
    finally:
        close()
    records = [
        {"values": v["values"], "handling": v["handling"], **o}
        for v in data["variants"]
        for o in v["outcomes"]
    ]
    return Table(data, records)


def envelope(
    scenario: Scenario,
    seeds: Any = None,
    step_deg: float = 15.0,
    max_kn: float = 60.0,
    tol_kn: float = 0.5,
    controller: Optional[str] = None,
    progress: Any = True,
) -> Table:
    """``unrep envelope``: for each direction relative to the supply ship's
    course, the highest wind (with its fully developed sea) at which the
    ship holds station. ``rows``: one per direction (``relative_deg``,
    ``wind_kn``, ``significant_height_ft``, ``limiting``, ...); the worst
    receiver of each run is in ``data["directions"][i]["trials"]``.
    ``seeds`` default to the scenario's seed and the two after it."""
    if seeds is None:
        seeds = [scenario.seed + i for i in range(3)]
    tick, close = _progress(progress, "envelope")
    try:
        data = json.loads(
            _unrep.envelope(
                scenario, _seeds(seeds), step_deg, max_kn, tol_kn, controller=controller, progress=tick
            )
        )
    finally:
        close()
    return Table(data, data["directions"])


def derive(hull: str, profile: str = "thesis-1996") -> Dict[str, Any]:
    """``unrep derive``: the hull's hydrodynamic derivatives (the thesis's
    names, non-dimensional unless the name carries a unit)."""
    return json.loads(_unrep.derive(hull, profile))


def maneuver(
    hull: str,
    kind: str = "turning",
    angle_deg: float = 35.0,
    speed_kn: Optional[float] = None,
    profile: str = "thesis-1996",
) -> Tuple[Dict[str, Any], Optional[Dict[str, np.ndarray]]]:
    """``unrep maneuver``: ``kind`` "turning" (``angle_deg`` of rudder,
    positive to starboard, negative to port), "zigzag" (``angle_deg``/
    ``angle_deg``, its sign the side of the first rudder) or "imo" (the
    MSC.137(76) report), at ``speed_kn`` (the hull's nominal speed by
    default; an MMG hull's approach speed, with ``profile`` ignored).
    Returns the figures (advance, tactical diameter, overshoots, criteria
    ...) and, for a turning circle or zigzag, its time history
    (``t_s``, ``along_ft``, ``across_ft``, ``heading_change_deg``,
    ``rudder_deg``, ``speed_kn``, ``travelled_ft``, ``yaw_rate_deg_s``,
    ``drift_deg``)."""
    text, cols = _unrep.maneuver(hull, kind, angle_deg, speed_kn, profile)
    return json.loads(text), (dict(cols) if cols is not None else None)

"""Monte Carlo sweeps: many closed-loop trials, in parallel, stored one by one, resumable.

Seed scheme (stated once, used everywhere)
------------------------------------------
* Evaluation trials use seeds ``0 .. N-1`` (:func:`evaluation_seeds`): trial ``k`` of every
  (scenario, controller) pair gets seed ``k``, so all controllers meet the same noise and
  perturbations.
* Training (parameter search, :mod:`pregme.experiments.tune_controller`) uses seeds from
  ``TRAINING_SEED_BASE = 1_000_000`` upward (:func:`training_seeds`), a range evaluation never
  reaches, so a tuned preset is never scored on the seeds it was tuned on.
* The seed is handed to :func:`pregme.sim.runner.run_trial`, which builds its own
  ``numpy.random.Generator`` from it: no global random state anywhere.

Storage (one directory per trial, written the moment the trial finishes)
-------------------------------------------------------------------------
``<out>/trials/<scenario>/<label>/seed-<seed:06d>/`` holds ``record.json`` (what this module
needs: spec, status, message, wall time, metrics) and whatever the result's own ``save(dir)``
writes (``series.npz`` and ``summary.json`` for a :class:`~pregme.sim.runner.TrialResult`).
The directory is first written under a temporary name and then renamed in one step, so a sweep
killed at any moment leaves only complete trials behind; the next run of the same sweep skips
them and runs only the missing ones. A stored trial whose settings (duration, controller
options) differ from the requested one is never reused: the sweep stops with an error instead. A trial that diverges, crashes or raises is stored with
its status and never stops the sweep.

Shared flights
--------------
Inside :func:`shared_flights` (``pregme reproduce`` opens one around all its sections), a trial
whose flight was already stored by any sweep of the block, under another label or in another
sweep directory, is not flown again: its stored files are linked (hard links, a copy where the
file system has none) into the new trial's directory and its ``record.json`` gets the new key and
spec plus ``"shared_from"`` (the directory it came from). What identifies a flight is its content
key (:func:`flight_key`): the full description of what the trial function flies (scenario,
controller, options, seed, duration, vehicle), never the label. Within one sweep, trials with the
same content key are flown once, with or without the block.
One sweep per folder, ended cleanly (:func:`output_lock`)
--------------------------------------------------------
A sweep holds ``<out>/.pregme-lock`` (its pid, host and start time) while it runs: a second sweep
into the same folder stops at once with one line naming the folder and the holder's pid
(:class:`~pregme.errors.ConfigError`, exit 2); a lock whose holder is gone is taken over with a
note. While it holds the lock, SIGTERM and SIGINT raise :class:`Interrupted` in the main thread:
the workers are stopped (their running trials are lost, every finished trial stays stored), the
lock is released, and ``pregme`` exits with 128 + the signal number (143, 130). A rerun resumes.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import contextvars
import functools
import hashlib
import inspect
import json
import math
import multiprocessing
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pregme.errors import ConfigError

EVALUATION_SEED_BASE = 0
TRAINING_SEED_BASE = 1_000_000

#: Status recorded when the trial function itself raised (not a simulator exit status).
STATUS_ERROR = "ERROR"
#: The status of a trial that flew to the end.
STATUS_OK = "OK"

BACKENDS = ("process", "threads", "ray", "serial")


def evaluation_seeds(n: int) -> list[int]:
    """Seeds of ``n`` evaluation trials: ``0 .. n-1``."""
    _check_count("trials", n)
    return list(range(EVALUATION_SEED_BASE, EVALUATION_SEED_BASE + n))


def training_seeds(n: int) -> list[int]:
    """Seeds of ``n`` training trials: ``1_000_000 .. 1_000_000 + n - 1`` (disjoint from evaluation)."""
    _check_count("training trials", n)
    return list(range(TRAINING_SEED_BASE, TRAINING_SEED_BASE + n))


def _check_count(name: str, n: int) -> None:
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1 or n >= TRAINING_SEED_BASE:
        raise ConfigError(f"{name}={n!r} is not valid; expected an integer in [1, {TRAINING_SEED_BASE - 1}]")


@dataclass(frozen=True)
class TrialSpec:
    """One trial of a sweep.

    Attributes
    ----------
    scenario : str
        Scenario name or TOML path (``pregme.scenarios.load_scenario``).
    controller : str
        Registered controller name (``pregme.controllers.CONTROLLERS``).
    seed : int
        Trial seed (see the module docstring for the scheme).
    label : str
        Name under which the trial is stored and reported; defaults to ``controller``. Two specs
        with the same controller but different ``controller_options`` need different labels
        (e.g. ``"pregme-checked"`` = ``"pregme"`` with the tuned preset's options).
    duration_s : float or None
        Flight length in s; None = the scenario's own.
    controller_options : dict
        Keyword options passed to the controller factory.
    """

    scenario: str
    controller: str
    seed: int
    label: str = ""
    duration_s: float | None = None
    controller_options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.controller)
        if not self.scenario:
            raise ConfigError("scenario='' is not valid; expected a scenario name or a TOML path")
        if "/" in self.label or self.label.startswith("."):
            raise ConfigError(f"label={self.label!r} is not valid; expected a name without '/' "
                              "that does not start with '.'")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ConfigError(f"seed={self.seed!r} is not valid; expected an integer >= 0")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ConfigError(f"duration_s={self.duration_s!r} is not valid; expected a finite value > 0 s")

    @property
    def scenario_name(self) -> str:
        """The scenario's name for storage: a TOML path's stem, otherwise the name itself."""
        return Path(self.scenario).stem if self.scenario.endswith(".toml") else self.scenario

    @property
    def key(self) -> str:
        """``scenario/label/seed-NNNNNN``: the trial's identity and its directory below ``trials/``."""
        return f"{self.scenario_name}/{self.label}/seed-{self.seed:06d}"


def trial_dir(out_dir: str | os.PathLike, spec: TrialSpec) -> Path:
    """Directory where ``spec``'s trial is (or will be) stored."""
    return Path(out_dir) / "trials" / spec.key


def make_specs(scenarios: Iterable[str], controllers: Iterable[str | tuple[str, str, dict]],
               n_trials: int, *, duration_s: float | None = None) -> list[TrialSpec]:
    """Every (scenario, controller, evaluation seed) combination.

    Parameters
    ----------
    scenarios : iterable of str
    controllers : iterable of str or (label, controller, options)
        A plain name, or a labelled controller with factory options.
    n_trials : int
        Trials per pair; seeds ``0 .. n_trials-1``.
    duration_s : float, optional
        Override of every scenario's flight length, s.
    """
    seeds = evaluation_seeds(n_trials)
    entries = [(c, c, {}) if isinstance(c, str) else c for c in controllers]
    return [TrialSpec(scenario=s, controller=ctrl, seed=seed, label=label, duration_s=duration_s,
                      controller_options=dict(opts))
            for s in scenarios for (label, ctrl, opts) in entries for seed in seeds]


def flight_description(spec: TrialSpec, *, vehicle: str = "paper") -> dict:
    """What :func:`run_real_trial` flies for ``spec`` (the label is only its name): the content of
    :func:`flight_key`. A trial function on another vehicle passes it."""
    return {"scenario": spec.scenario, "controller": spec.controller, "seed": spec.seed,
            "duration_s": spec.duration_s, "controller_options": spec.controller_options, "vehicle": vehicle}


def describes_flights(describe: Callable[[TrialSpec], dict]):
    """Decorator of a trial function: ``describe(spec)`` is the flight it flies for ``spec`` (see
    :func:`flight_description`), so that sweeps can share its stored trials. A trial function
    without one never shares."""
    def mark(trial_fn):
        trial_fn.flight_description = describe
        return trial_fn
    return mark


@describes_flights(flight_description)
def run_real_trial(spec: TrialSpec):
    """The default trial function: one closed-loop flight in the MuJoCo simulator."""
    from pregme.sim.runner import run_trial

    return run_trial(spec.scenario, spec.controller, seed=spec.seed, duration_s=spec.duration_s,
                     controller_options=dict(spec.controller_options) or None)


@dataclass
class _Outcome:
    """What a worker sends back: the result object, or the error that replaced it."""

    spec: TrialSpec
    result: Any
    error: str
    wall_time_s: float


def _execute(trial_fn: Callable[[TrialSpec], Any], spec: TrialSpec) -> _Outcome:
    """Run one trial; never raises (an exception becomes an ERROR outcome)."""
    start = time.perf_counter()
    try:
        result = trial_fn(spec)
        return _Outcome(spec, result, "", time.perf_counter() - start)
    except Exception:  # a broken trial is recorded, the sweep goes on
        return _Outcome(spec, None, traceback.format_exc(limit=8), time.perf_counter() - start)


def _status_name(status: Any) -> str:
    return getattr(status, "name", None) or str(status)


def _jsonable(obj: Any) -> Any:
    """Numbers, arrays and enums as plain JSON; non-finite floats as None."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if hasattr(obj, "name") and hasattr(obj, "value"):  # enum
        return obj.name
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


@functools.lru_cache(maxsize=1)
def code_version() -> dict:
    """The code a trial ran with: package version, ``source_sha256`` (a hash of every file of the
    installed package, compiled modules included: the same hash, the same code, with or without git),
    and the git commit with whether the work tree had changes, found from the package's own checkout
    or, for a ``pip install`` from a clone, from the directory pip recorded (``direct_url.json``)."""
    import pregme

    package = Path(pregme.__file__).resolve().parent
    out = {"version": pregme.__version__, "commit": None, "dirty": None, "source_sha256": _source_hash(package)}
    for root in (package.parents[1], _installed_from()):
        if root is None or not (root / ".git").exists():
            continue
        try:
            run = functools.partial(subprocess.run, cwd=root, capture_output=True, text=True, timeout=10)
            head = run(["git", "rev-parse", "--short=12", "HEAD"])
            if head.returncode == 0:
                out["commit"] = head.stdout.strip()
                status = run(["git", "status", "--porcelain", "--untracked-files=no", "--", "src", "cpp"])
                out["dirty"] = bool(status.stdout.strip()) if status.returncode == 0 else None
                break
        except (OSError, subprocess.SubprocessError):
            pass
    return out


def _source_hash(package: Path) -> str:
    import hashlib

    digest = hashlib.sha256()
    for path in sorted(p for p in package.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def _installed_from() -> Path | None:
    """The local directory ``pip install`` took the package from (PEP 610 ``direct_url.json``), if any."""
    from importlib import metadata
    from urllib.parse import unquote, urlparse

    try:
        text = metadata.distribution("pregme").read_text("direct_url.json")
        url = urlparse(json.loads(text)["url"]) if text else None
    except (metadata.PackageNotFoundError, KeyError, ValueError, OSError):
        return None
    return Path(unquote(url.path)) if url is not None and url.scheme == "file" else None


def _staging_dir(out_dir: Path, spec: TrialSpec) -> tuple[Path, Path]:
    """(final, tmp): the trial's directory and an empty staging directory beside it (this process's)."""
    final = trial_dir(out_dir, spec)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".{final.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    return final, tmp


def _publish(tmp: Path, final: Path, record: dict) -> bool:
    """Write ``record`` into ``tmp`` and rename it to ``final`` in one step (the trial is either complete
    or absent); False, and ``tmp`` removed, where another run of the same sweep stored it meanwhile."""
    (tmp / "record.json").write_text(json.dumps(record, indent=1, sort_keys=True))
    try:
        os.rename(tmp, final)
    except OSError:  # stored meanwhile: keep the first
        shutil.rmtree(tmp, ignore_errors=True)
        return False
    return True


def _store(out_dir: Path, outcome: _Outcome) -> dict:
    """Write one finished trial atomically; returns its record."""
    spec, result = outcome.spec, outcome.result
    final, tmp = _staging_dir(out_dir, spec)
    if result is None:
        status, message, metrics, summary, has_series = STATUS_ERROR, outcome.error, {}, {}, False
    else:
        status = _status_name(result.status)
        message = str(getattr(result, "message", ""))
        metrics = dict(getattr(result, "metrics", {}) or {})
        summary = result.summary() if hasattr(result, "summary") else {}
        result.save(tmp)
        has_series = (tmp / "series.npz").exists()
    record = _jsonable({
        "key": spec.key,
        "spec": asdict(spec),
        "status": status,
        "message": message,
        "wall_time_s": outcome.wall_time_s,
        "sim_time_s": getattr(result, "sim_time_s", None),
        "metrics": metrics,
        "summary": summary,
        "has_series": has_series,
        "code": code_version(),
    })
    return record if _publish(tmp, final, record) else load_record(final)


def load_record(path: str | os.PathLike) -> dict:
    """A stored trial's ``record.json`` with its directory under ``"dir"``."""
    path = Path(path)
    record = json.loads((path / "record.json").read_text())
    record["dir"] = str(path)
    return record


def is_stored(out_dir: str | os.PathLike, spec: TrialSpec) -> bool:
    """Whether ``spec``'s trial is already complete in ``out_dir``."""
    return (trial_dir(out_dir, spec) / "record.json").is_file()


def _remove_partial(out_dir: Path, specs: Sequence[TrialSpec]) -> None:
    """Delete temporary directories left by a sweep that was killed mid-write."""
    for parent in {trial_dir(out_dir, s).parent for s in specs}:
        if parent.is_dir():
            for entry in parent.glob(".seed-*.tmp-*"):
                shutil.rmtree(entry, ignore_errors=True)


def _progress(total: int, initial: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, disable=not enabled, desc=desc, unit="trial",
                dynamic_ncols=True)


LOCK_NAME = ".pregme-lock"
_held_locks: dict[Path, int] = {}  # lock path -> depth: a process may re-enter its own lock


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGINT arrived while a sweep ran (``signum``: which); a KeyboardInterrupt, so every
    path that stops workers on Ctrl-C stops them for both."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = int(signum)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def _read_lock(path: Path) -> tuple[int, str, str] | None:
    """(pid, host, since) of a lock file, None if it is gone or unreadable."""
    try:
        pid, host, since = path.read_text().split()[:3]
        return int(pid), host, since
    except (OSError, ValueError):
        return None


def _acquire(path: Path) -> None:
    mine = f"{os.getpid()} {socket.gethostname()} {time.strftime('%Y-%m-%dT%H:%M:%S')}\n"
    for _ in range(3):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _read_lock(path)
            if holder is not None:
                pid, host, since = holder
                if host != socket.gethostname() or _pid_alive(pid):
                    raise ConfigError(f"out={str(path.parent)!r} is in use by another sweep (pid {pid} on {host}, "
                                      f"since {since}); wait for it to end or use another --out") from None
                print(f"note: out={str(path.parent)!r}: the sweep that held it (pid {pid}, since {since}) is gone; "
                      "taking it over", file=sys.stderr)
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)
            continue
        with os.fdopen(fd, "w") as f:
            f.write(mine)
        return
    raise ConfigError(f"out={str(path.parent)!r}: its lock {LOCK_NAME} could not be taken; remove it if no "
                      "sweep runs there")


@contextlib.contextmanager
def _signals_interrupt():
    """SIGTERM and SIGINT raise :class:`Interrupted` in the main thread (where their handlers are the
    defaults), the previous handlers restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for sig, default in ((signal.SIGTERM, signal.SIG_DFL), (signal.SIGINT, signal.default_int_handler)):
        if signal.getsignal(sig) is default:
            previous[sig] = signal.signal(sig, _raise_interrupted)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


@contextlib.contextmanager
def output_lock(out_dir: str | os.PathLike):
    """Hold ``out_dir``'s lock (module docstring) for the block; re-entrant within one process."""
    path = Path(out_dir).resolve() / LOCK_NAME
    if path in _held_locks:
        _held_locks[path] += 1
        try:
            yield
        finally:
            _held_locks[path] -= 1
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    _acquire(path)
    _held_locks[path] = 1
    try:
        with _signals_interrupt():
            yield
    finally:
        del _held_locks[path]
        holder = _read_lock(path)
        if holder is not None and holder[0] == os.getpid():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)


def locks_output(fn):
    """Decorator: ``fn(..., out_dir, ...)`` runs holding :func:`output_lock` on its ``out_dir`` argument."""
    sig = inspect.signature(fn)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with output_lock(sig.bind(*args, **kwargs).arguments["out_dir"]):
            return fn(*args, **kwargs)

    return wrapper


@locks_output
def run_sweep(specs: Sequence[TrialSpec], out_dir: str | os.PathLike, *,
              trial_fn: Callable[[TrialSpec], Any] | None = None, backend: str = "process",
              workers: int | None = None, address: str | None = None, progress: bool = True,
              desc: str = "trials") -> list[dict]:
    """Run every trial of ``specs`` not yet stored in ``out_dir``; return all their records.

    Parameters
    ----------
    specs : sequence of TrialSpec
        The trials; keys must be unique.
    out_dir : path
        Sweep directory (trials go under ``out_dir/trials``). Rerunning with the same specs resumes.
    trial_fn : callable, optional
        ``trial_fn(spec) -> result`` with ``.status``, ``.message``, ``.metrics``, ``.summary()``,
        ``.save(dir)``; default :func:`run_real_trial` (the MuJoCo simulator). Must be picklable
        (a module-level function) for the ``process`` and ``ray`` backends.
    backend : {"process", "threads", "ray", "serial"}
        Local worker processes (default), threads of this process, a Ray cluster, or this process
        one trial after the other (debugging). ``threads`` runs in parallel only where a trial
        releases the GIL: the compiled runner's loop does (:mod:`pregme.sim.compiled`), set-up and
        the Python runner do not; a trial that crashes the interpreter takes the sweep with it
        (``process`` isolates that).
    workers : int, optional
        Worker processes for ``process``, threads for ``threads`` (default: the CPU count, at most
        the number of trials).
    address : str, optional
        Ray cluster address (``ray.init(address=...)``); default: a running local Ray, else a new one.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    list of dict
        One record per spec, in the order of ``specs`` (see :func:`load_record`).
    """
    if backend not in BACKENDS:
        raise ConfigError(f"backend={backend!r} is not valid; expected one of {', '.join(BACKENDS)}")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"workers={workers!r} is not valid; expected an integer >= 1")
    counts = Counter(s.key for s in specs)
    dup = sorted(k for k, n in counts.items() if n > 1)
    if dup:
        raise ConfigError(f"specs contain duplicate trials: {', '.join(dup[:3])}")
    start = time.perf_counter()
    out_dir = Path(out_dir)
    (out_dir / "trials").mkdir(parents=True, exist_ok=True)
    _remove_partial(out_dir, specs)
    trial_fn = trial_fn or run_real_trial
    todo = []
    for spec in specs:
        if not is_stored(out_dir, spec):
            todo.append(spec)
        elif load_record(trial_dir(out_dir, spec))["spec"] != _jsonable(asdict(spec)):
            # Resuming must never mix trials of different settings under one name.
            raise ConfigError(f"out={str(out_dir)!r} already holds trial {spec.key} flown with other "
                              "settings (duration or controller options); use another output directory")
    todo, copies = _share_flights(todo, out_dir, trial_fn)
    bar = _progress(len(specs), len(specs) - len(todo), progress, desc)
    try:
        if todo:
            if backend == "serial":
                for spec in todo:
                    _store(out_dir, _execute(trial_fn, spec))
                    bar.update(1)
            elif backend == "process":
                _run_processes(todo, out_dir, trial_fn, workers, bar)
            elif backend == "threads":
                _run_threads(todo, out_dir, trial_fn, workers, bar)
            else:
                _run_ray(todo, out_dir, trial_fn, address, bar)
    finally:
        bar.close()
    _link_copies(out_dir, copies, trial_fn)
    records = [load_record(trial_dir(out_dir, s)) for s in specs]
    _remember_flights(specs, records, trial_fn, desc, len(todo), len(copies), time.perf_counter() - start)
    return records


# ----------------------------------------------------------------------------------------------
# Shared flights (module docstring): one flight per content key

@dataclass
class FlightShare:
    """The open :func:`shared_flights` block: its index and what each of its sweeps did."""

    #: content key (:func:`flight_key`) -> directory of a stored trial that flew it
    index: dict[str, str] = field(default_factory=dict)
    #: one entry per run_sweep: desc, trials, flown, shared (linked to a stored flight), seconds
    sweeps: list[dict] = field(default_factory=list)

    def timing_line(self, total_s: float) -> str:
        """Where the time went, per sweep (by its ``desc``) and the rest (figures, tables, report)."""
        parts = []
        for sw in self.sweeps:
            counts = f"{sw['trials']} trials: {sw['flown']} flown, {sw['shared']} shared"
            parts.append(f"{sw['desc']} {sw['seconds']:.0f} s ({counts})")
        rest = total_s - sum(sw["seconds"] for sw in self.sweeps)
        return f"time per section: {'; '.join(parts)}; figures, tables and report {rest:.0f} s; total {total_s:.0f} s"


_SHARED: contextvars.ContextVar[FlightShare | None] = contextvars.ContextVar("pregme_shared_flights", default=None)


@contextlib.contextmanager
def shared_flights():
    """Within this block, every :func:`run_sweep` reuses the flights stored by the block's earlier
    sweeps (any sweep directory) instead of flying them again. Yields the :class:`FlightShare`; a
    block opened inside another joins it. Also a decorator (``@shared_flights()``)."""
    outer = _SHARED.get()
    if outer is not None:
        yield outer
        return
    token = _SHARED.set(FlightShare())
    try:
        yield _SHARED.get()
    finally:
        _SHARED.reset(token)


def flight_key(spec: TrialSpec, trial_fn: Callable[[TrialSpec], Any]) -> str | None:
    """The content key of the flight ``trial_fn`` flies for ``spec`` (a hash of its full description),
    or None when the trial function does not describe its flights (:func:`describes_flights`)."""
    describe = getattr(trial_fn, "flight_description", None)
    if describe is None:
        return None
    text = json.dumps(_jsonable(describe(spec)), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _share_flights(todo: list[TrialSpec], out_dir: Path, trial_fn) -> tuple[list[TrialSpec], list]:
    """Split the trials to run into those to fly (one per content key, none already stored in the
    shared index) and ``(spec, source)`` pairs to link once the sources are stored (a source: a
    stored directory, or a spec of this sweep)."""
    share = _SHARED.get()
    index = share.index if share is not None else {}
    fly: list[TrialSpec] = []
    copies: list = []
    first: dict[str, TrialSpec] = {}
    for spec in todo:
        key = flight_key(spec, trial_fn)
        if key is None:
            fly.append(spec)
        elif key in index and (Path(index[key]) / "record.json").is_file():
            copies.append((spec, Path(index[key])))
        elif key in first:
            copies.append((spec, first[key]))
        else:
            first[key] = spec
            fly.append(spec)
    return fly, copies


def _link_copies(out_dir: Path, copies: list, trial_fn) -> None:
    """Store each ``(spec, source)`` as a copy of its source's stored trial (module docstring)."""
    for spec, source in copies:
        src = source if isinstance(source, Path) else trial_dir(out_dir, source)
        record = load_record(src)
        if record["status"] == STATUS_ERROR:  # the source raised (maybe a lost worker): fly this one itself
            _store(out_dir, _execute(trial_fn, spec))
            continue
        final, tmp = _staging_dir(out_dir, spec)
        for f in src.iterdir():
            if f.name != "record.json" and f.is_file():
                try:
                    os.link(f, tmp / f.name)
                except OSError:
                    shutil.copy2(f, tmp / f.name)
        record.pop("dir")
        record.update(key=spec.key, spec=_jsonable(asdict(spec)), shared_from=str(src))
        _publish(tmp, final, record)


def _remember_flights(specs: Sequence[TrialSpec], records: Sequence[dict], trial_fn, desc: str, flown: int,
                      shared: int, seconds: float) -> None:
    """Put this sweep's stored flights into the open :func:`shared_flights` block's index, and its counts."""
    share = _SHARED.get()
    if share is None:
        return
    for spec, record in zip(specs, records):
        key = flight_key(spec, trial_fn)
        if key is not None and record["status"] != STATUS_ERROR:
            share.index.setdefault(key, record["dir"])
    share.sweeps.append({"desc": desc, "trials": len(specs), "flown": flown, "shared": shared,
                         "seconds": seconds})


def _run_threads(todo, out_dir, trial_fn, workers, bar) -> None:
    """Run ``todo`` in worker threads of this process; each finished trial is stored (by this
    thread) the moment it ends. Ctrl-C cancels the trials not yet started; running ones finish."""
    n = min(workers or os.cpu_count() or 1, len(todo))
    pool = cf.ThreadPoolExecutor(max_workers=n, thread_name_prefix="pregme-trial")
    try:
        futures = [pool.submit(_execute, trial_fn, spec) for spec in todo]
        for fut in cf.as_completed(futures):
            _store(out_dir, fut.result())  # _execute never raises
            bar.update(1)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_processes(todo, out_dir, trial_fn, workers, bar) -> None:
    """Run ``todo`` in worker processes; survive a worker that dies (segfault, kill).

    When a worker dies, the pool breaks and every unfinished trial is retried in a new pool; if
    that breaks too, the unfinished trials run one per fresh process, so only a trial that kills
    its own process is recorded as ``ERROR`` ("worker process died").
    """
    n = min(workers or os.cpu_count() or 1, len(todo))
    pending = _pool_round(todo, out_dir, trial_fn, n, bar)
    if pending:
        pending = _pool_round(pending, out_dir, trial_fn, n, bar)
    for spec in pending:  # isolate: whichever dies alone is the culprit
        if _pool_round([spec], out_dir, trial_fn, 1, bar):
            _store(out_dir, _Outcome(spec, None, "worker process died (killed or crashed) while "
                                     "running this trial, twice in a row", math.nan))
            bar.update(1)


def _pool_round(specs, out_dir, trial_fn, n, bar) -> list[TrialSpec]:
    """One pool over ``specs``; returns the specs left unfinished because the pool broke."""
    # "spawn": a fresh interpreter per worker, so no MuJoCo/OpenGL/thread state is inherited.
    ctx = multiprocessing.get_context("spawn")
    unfinished = []
    pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx)
    try:
        futures = {pool.submit(_execute, trial_fn, spec): spec for spec in specs}
        for fut in cf.as_completed(futures):
            try:
                outcome = fut.result()
            except cf.process.BrokenProcessPool:
                unfinished.append(futures[fut])
                continue
            _store(out_dir, outcome)
            bar.update(1)
    except BaseException:  # Ctrl-C or an error here: stop the running trials, do not wait for them
        _terminate(pool)
        raise
    pool.shutdown(wait=True)
    return unfinished


def _terminate(pool: cf.ProcessPoolExecutor) -> None:
    """Stop a pool's workers now: their current trials are lost (never stored), nothing else is."""
    stop = getattr(pool, "terminate_workers", None)  # public from Python 3.14
    if stop is not None:
        stop()
        return
    # Before 3.14 there is no public way; take the processes before shutdown() forgets them.
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()


def _run_ray(todo, out_dir, trial_fn, address, bar) -> None:
    try:
        import ray
    except ImportError:
        raise ConfigError("backend='ray' needs Ray: install the optional extra, pip install 'pregme[ray]'") from None
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(_execute)
    spec_of = {remote.remote(trial_fn, spec): spec for spec in todo}
    pending = list(spec_of)
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    outcome = ray.get(ref)
                except Exception as err:  # the worker died (after Ray's own retries) or the task was lost
                    outcome = _Outcome(spec_of[ref], None, f"Ray task failed: {type(err).__name__}: {err}",
                                       math.nan)
                _store(out_dir, outcome)
                bar.update(1)
    except BaseException:  # Ctrl-C: cancel what the cluster still runs for this sweep
        for ref in pending:
            ray.cancel(ref, force=True)
        raise


def load_sweep(out_dir: str | os.PathLike) -> list[dict]:
    """Every trial record stored under ``out_dir/trials``, sorted by key."""
    root = Path(out_dir) / "trials"
    return sorted((load_record(p.parent) for p in root.glob("*/*/seed-*/record.json")),
                  key=lambda r: r["key"])


def load_series(record: dict) -> dict[str, np.ndarray]:
    """The stored time series of a trial (``series.npz``); empty when it has none."""
    path = Path(record["dir"]) / "series.npz"
    if not record.get("has_series") or not path.is_file():
        return {}
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}

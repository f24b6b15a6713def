"""The kernel's entry points compiled once per machine, with one signature each, and said so.

Numba compiles a kernel entry point on its first call and caches the machine code on disk (in
``__pycache__``, or ``NUMBA_CACHE_DIR``). Left to itself it compiles one specialisation per
combination of argument types it meets, and a read-only array (the frozen arrays of a
:class:`~evsim.cycles.DriveCycle`) is a different type from a writable one: a command that
drives a cycle and one that runs a trip of the user's own arrays would each compile the same
time loop. :func:`ensure_compiled` compiles each entry point for read-only inputs — a writable
array converts to that type safely — and then stops further specialisation, so one compiled
loop serves every call; on an empty cache it first says so on stderr.

A cold compile is spread over processes when the machine has more than one core: numba
compiles one function at a time per process (its compiler holds a lock, and most of the time is
its own Python: type inference, inlining, lowering), so the entry points that share no step
functions are compiled by helper processes into the same on-disk cache while this process
compiles the first group, and this process then loads them from the cache. A helper that fails
(or a cache it cannot write) costs nothing but time: whatever is still missing is compiled here.
``EVSIM_COMPILE_JOBS=1`` keeps it all in this process.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any, TextIO

#: Time [s] the cold compile of every entry point took in one process on the development
#: machines (2 shared cores): 52.6 s of wall time on a Sapphire-Rapids-class Xeon (48–50 s
#: before the power-curve model joined the vectorised kernel, 62 s before the step's functions
#: lost their reference counting), ≈ 72 s of CPU on a 2.45 GHz AMD Zen 3; the announcement
#: quotes the range when the compile stays in one process.
TYPICAL_COMPILE_S = (50, 75)
#: Wall time [s] of the same cold compile spread over processes (:func:`compile_jobs` ≥ 2):
#: 26.6–27.0 s on the Xeon's 2 cores, 37–40 s on the Zen 3's (the scalar trace and pedal loops
#: here, the two fast-mode widths in two helpers); with more cores the largest group bounds it.
TYPICAL_PARALLEL_COMPILE_S = (25, 40)

_done = False


def _entry_points() -> list[tuple[Any, tuple]]:  # (numba dispatcher, signature)
    """(dispatcher, argument types) of each kernel entry point that exists."""
    from numba import types

    from evsim import kernel as K

    f8, i8 = types.float64, types.int64
    writable2, writable3 = types.Array(f8, 2, "C"), types.Array(f8, 3, "C")
    readonly1 = types.Array(f8, 1, "C", readonly=True)
    flags1 = types.Array(types.boolean, 1, "C")
    rows1 = types.Array(i8, 1, "C")
    wanted = {
        # params, state, time_s, speed_mps, grade, time_constant_s, rec, n_record, skip,
        # ambient_k (per step, or empty)
        "_trace_parallel": (writable2, writable2, readonly1, readonly1, readonly1, f8,
                            writable3, i8, flags1, readonly1),
        # params, state, pedal, grade, dt, stop_speed_mps, rec, n_record
        "_pedal_parallel": (writable2, writable2, readonly1, readonly1, f8, f8, writable3, i8),
        # the vectorised fast mode: params, state, time_s, speed_mps, grade, rec, n_record, rows
        "fast_parallel": (writable2, writable2, readonly1, readonly1, readonly1, writable3, i8,
                          rows1),
        # the same for one vehicle (a block of one lane)
        "fast_single": (writable2, writable2, readonly1, readonly1, readonly1, writable3, i8,
                        rows1),
    }
    wanted.update(getattr(K, "ENTRY_SIGNATURES", {}))  # a kernel may declare its own
    homes = [K] + [m for m in (getattr(K, "loops", None), getattr(K, "fast", None))
                   if m is not None]
    found = []
    for name, sig in wanted.items():
        home = next((m for m in homes if hasattr(m, name)), None)
        if home is not None:
            found.append((getattr(home, name), sig))
    return found


def _cached(dispatcher, sig: tuple) -> bool:
    """Whether the on-disk cache holds ``dispatcher`` compiled for ``sig`` (numba's own index;
    anything unexpected counts as not cached)."""
    try:
        cache = dispatcher._cache
        index = cache._cache_file._load_index()
        return cache._index_key(sig, dispatcher.targetctx.codegen()) in index
    except Exception:  # noqa: BLE001 - a numba internal changed: assume a compile is coming
        return False


def ensure_compiled(stream: TextIO | None = sys.stderr) -> bool:
    """Compile (or load from the cache) every kernel entry point once per process.

    On an empty or stale cache, writes one line to ``stream`` first (None: silent). Returns
    whether anything had to be compiled. Does nothing when numba's JIT is disabled.
    """
    global _done
    if _done or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return False
    entries = _entry_points()
    cold = [(d, sig) for d, sig in entries if not _cached(d, sig)]
    if cold and stream is not None:
        low, high = TYPICAL_COMPILE_S if compile_jobs() < 2 else TYPICAL_PARALLEL_COMPILE_S
        try:
            stream.write(f"evsim: compiling the kernel once ({low}–{high} s; later "
                         "runs start at once)…\n")
            stream.flush()
        except (OSError, ValueError):  # a closed or broken stream never stops the run
            pass
    helpers = _start_helpers(cold)
    try:
        for dispatcher, sig in entries:
            try:
                if tuple(sig) not in dispatcher.overloads:
                    if helpers and dispatcher.__name__ in helpers["names"]:
                        _wait(helpers)  # theirs: compiled there, loaded here from the cache
                    dispatcher.compile(sig)
            except Exception:  # noqa: BLE001 - the kernel's arguments changed: let numba
                continue  # compile on the first call, as it would without this module
            # one specialisation serves every call: writable arrays convert to read-only ones
            dispatcher.disable_compile()
    finally:
        _stop(helpers)
    _done = True
    return bool(cold)


#: Entry points that share step functions, compiled in the same process (every other entry
#: point is a group of its own).
COMPILE_GROUPS = (("_trace_parallel", "_pedal_parallel"),)


def _groups(names: list[str]) -> list[list[str]]:
    """``names`` in compile groups, in the order given."""
    out: list[list[str]] = []
    for name in names:
        shared = next((g for g in COMPILE_GROUPS if name in g), None)
        home = next((g for g in out if shared is not None and g[0] in shared), None)
        if home is None:
            out.append([name])
        else:
            home.append(name)
    return out


def compile_jobs() -> int:
    """Processes a cold compile may use: ``EVSIM_COMPILE_JOBS`` if set, else the cores this
    process may run on."""
    raw = os.environ.get("EVSIM_COMPILE_JOBS", "").strip()
    if raw:
        try:
            return max(1, int(raw))
        except ValueError:
            return 1
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def _start_helpers(cold: list[tuple[Any, tuple]]) -> dict | None:
    """Start a helper process for each cold compile group after the first (this process
    compiles the first), at most :func:`compile_jobs` of them (one more process than cores:
    the groups are unequal, and the smaller ones share a core). None if there are none."""
    groups = _groups([d.__name__ for d, _sig in cold])
    jobs = compile_jobs()
    if jobs < 2 or len(groups) < 2:
        return None
    import evsim

    home = os.path.dirname(os.path.dirname(os.path.abspath(evsim.__file__)))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([home] + [p for p in env.get("PYTHONPATH", "").split(
        os.pathsep) if p])
    env["EVSIM_COMPILE_JOBS"] = "1"
    code = "import sys; from evsim import warmup; sys.exit(warmup._compile_named(sys.argv[1:]))"
    procs, names, started = [], set(), []
    for group in groups[1:jobs + 1]:
        try:
            procs.append(subprocess.Popen([sys.executable, "-c", code, *group], env=env,
                                          stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
        except OSError:  # no process to spare: this process compiles the group itself
            continue
        names.update(group)
        started.append(group)
    return {"procs": procs, "names": names, "groups": started} if procs else None


def _compile_named(names: list[str]) -> int:
    """A helper process's job: compile the named entry points (into the on-disk cache)."""
    for dispatcher, sig in _entry_points():
        if dispatcher.__name__ in names:
            dispatcher.compile(sig)
    return 0


#: Exit codes of the helper processes of this process's cold compile, by entry point (what a
#: test or a curious user can check; empty when none ran).
helper_exit_codes: dict[str, int] = {}


def _wait(helpers: dict) -> None:
    """Wait for every helper process to end (whatever its outcome)."""
    for proc, group in zip(helpers["procs"], helpers["groups"], strict=True):
        code = proc.wait()
        helper_exit_codes.update({name: code for name in group})
    helpers["names"] = set()  # nothing left to wait for


def _stop(helpers: dict | None) -> None:
    """End the helper processes still running (after an interruption or an error here)."""
    for proc in (helpers or {}).get("procs", []):
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def compile_on_first_run(stream: TextIO | None = None) -> None:
    """Make the first kernel run of this process call :func:`ensure_compiled` first.

    For the command line: a command that stops at an input error never waits for a compile,
    and one that runs says once, before the wait, that it is compiling. The kernel's public
    drivers (``run_trace``, ``run_pedal``) are wrapped in place; the wrappers step aside after
    the first call. ``stream=None`` writes to whatever ``sys.stderr`` is at that moment (a
    stream captured when the wrappers were installed may be closed by then).
    """
    from evsim import kernel as K

    for name in ("run_trace", "run_pedal"):
        driver = getattr(K, name, None)
        if driver is None or getattr(driver, "_evsim_first_run", False):
            continue

        def first_run(*args, _driver=driver, _name=name, **kwargs):
            for other in ("run_trace", "run_pedal"):  # restore both drivers
                wrapped = getattr(K, other, None)
                setattr(K, other, getattr(wrapped, "_evsim_driver", wrapped))
            ensure_compiled(sys.stderr if stream is None else stream)
            return _driver(*args, **kwargs)

        first_run._evsim_first_run = True  # type: ignore[attr-defined]
        first_run._evsim_driver = driver  # type: ignore[attr-defined]
        setattr(K, name, first_run)


def remove_first_run_hooks() -> None:
    """Put the kernel's drivers back if :func:`compile_on_first_run` wrapped them and no kernel
    ran (a command that stopped at an input error): nothing outlives the command. Imports
    nothing (it runs while the command exits, perhaps after a Ctrl-C cut an import short)."""
    K = sys.modules.get("evsim.kernel")
    if K is None:
        return
    for name in ("run_trace", "run_pedal"):
        wrapped = getattr(K, name, None)
        if getattr(wrapped, "_evsim_first_run", False):
            setattr(K, name, wrapped._evsim_driver)  # type: ignore[union-attr]

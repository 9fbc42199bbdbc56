"""LIGGGHTS as a C library (``libliggghts.so.3``, Debian package libliggghts3), driven through ctypes
from a worker subprocess.

A LIGGGHTS ERROR calls ``exit()`` in the process that holds the library, so the library never
lives in the caller's process: `Library` starts a worker (``python -m granuflow.engine.library``,
a fresh interpreter joined by a socket pair, so no ``__main__`` guard is needed), sends it
batches of operations over a pipe and turns a dead worker into an `EngineError` that quotes
LIGGGHTS's own ERROR line from the log. One rank only (``lammps_open_no_mpi``).

Per-atom arrays cross the pipe sorted by atom id (LIGGGHTS reorders its local arrays at every
neighbour rebuild), so callers never see the storage order. Nothing here needs the C header
(libliggghts-dev); the signatures are those of LIGGGHTS 3.8.0's ``src/library.h``:

    void lammps_open_no_mpi(int, char **, void **);     char *lammps_command(void *, char *);
    void lammps_file(void *, char *);                   void lammps_close(void *);
    void *lammps_extract_global(void *, char *);        void *lammps_extract_atom(void *, char *);
    void *lammps_extract_fix(void *, char *, int style, int type, int i, int j);
    int lammps_get_natoms(void *);

Example::

    with Library(run_dir) as lmp:
        lmp.commands(deck_lines)
        lmp.run(0)
        state = lmp.gather(["x", "v", "radius"])     # dict of arrays, rows sorted by id
        lmp.scatter_fix("gfcpl", values)             # a `fix property/atom` vector, rows sorted by id
        lmp.run(100, pre=False, post=False)
"""

from __future__ import annotations

import ctypes
import os
import signal
import socket
import subprocess
import sys
import traceback
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from granuflow.errors import EngineError

LIBRARY = "libliggghts.so.3"
INSTALL_HINT = "install it with `apt-get install -y libliggghts3` (the liggghts package pulls it in)"
#: Per-atom arrays of LIGGGHTS 3.8.0 (atom_style granular): name -> (ctype, columns).
ATOM_ARRAYS = {
    "x": ("double", 3), "v": ("double", 3), "f": ("double", 3), "omega": ("double", 3), "torque": ("double", 3),
    "radius": ("double", 1), "rmass": ("double", 1), "density": ("double", 1),
    "id": ("int", 1), "type": ("int", 1), "mask": ("int", 1), "image": ("int", 1),
}
#: Image flags of this build: 10 bits per dimension, offset 512 (IMGMAX).
_IMGMAX, _IMGBITS = 512, 10


def decode_image(image) -> np.ndarray:
    """LIGGGHTS packed image flags -> (n, 3) integer periodic image counts."""
    image = np.asarray(image, np.int64)
    mask = (1 << _IMGBITS) - 1
    return np.stack([(image & mask) - _IMGMAX, ((image >> _IMGBITS) & mask) - _IMGMAX,
                     (image >> (2 * _IMGBITS)) - _IMGMAX], axis=-1)


# ----------------------------------------------------------------------------- worker side

class _Handle:
    """The library and one LIGGGHTS instance, inside the worker process."""

    def __init__(self, path: str, args: list[str]):
        try:
            lib = ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
        except OSError as exc:
            raise EngineError(f"LIGGGHTS library '{path}' cannot be loaded ({exc}); {INSTALL_HINT}") from None
        c_void_p, c_char_p, c_int = ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int
        lib.lammps_open_no_mpi.argtypes = [c_int, ctypes.POINTER(c_char_p), ctypes.POINTER(c_void_p)]
        lib.lammps_open_no_mpi.restype = None
        lib.lammps_command.argtypes = [c_void_p, c_char_p]
        lib.lammps_command.restype = c_char_p
        lib.lammps_file.argtypes = [c_void_p, c_char_p]
        lib.lammps_file.restype = None
        lib.lammps_close.argtypes = [c_void_p]
        lib.lammps_close.restype = None
        lib.lammps_extract_global.argtypes = [c_void_p, c_char_p]
        lib.lammps_extract_global.restype = c_void_p
        lib.lammps_extract_atom.argtypes = [c_void_p, c_char_p]
        lib.lammps_extract_atom.restype = c_void_p
        lib.lammps_extract_fix.argtypes = [c_void_p, c_char_p, c_int, c_int, c_int, c_int]
        lib.lammps_extract_fix.restype = c_void_p
        lib.lammps_get_natoms.argtypes = [c_void_p]
        lib.lammps_get_natoms.restype = c_int
        self.lib = lib
        argv = [b"liggghts", *(a.encode() for a in args)]
        self._argv = (c_char_p * len(argv))(*argv)  # kept alive: LIGGGHTS may keep pointers into argv
        self.ptr = c_void_p()
        lib.lammps_open_no_mpi(len(argv), self._argv, ctypes.byref(self.ptr))
        if not self.ptr:
            raise EngineError("lammps_open_no_mpi returned no instance")

    # -- primitives
    def nlocal(self) -> int:
        p = self.lib.lammps_extract_global(self.ptr, b"nlocal")
        return ctypes.cast(p, ctypes.POINTER(ctypes.c_int))[0]

    def _view(self, p, ctype: str, cols: int, n: int) -> np.ndarray:
        if n == 0:
            return np.zeros((0, cols) if cols > 1 else 0, float if ctype == "double" else np.int32)
        if ctype == "double" and cols > 1:
            rows = ctypes.cast(p, ctypes.POINTER(ctypes.POINTER(ctypes.c_double)))
            return np.ctypeslib.as_array(rows[0], shape=(n, cols))  # memory->create: one contiguous block
        base = ctypes.POINTER(ctypes.c_double if ctype == "double" else ctypes.c_int)
        return np.ctypeslib.as_array(ctypes.cast(p, base), shape=(n,))

    def atom_view(self, name: str) -> np.ndarray:
        """A live view of local atoms' array `name` (storage order; valid until the next run)."""
        if name not in ATOM_ARRAYS:
            raise EngineError(f"per-atom array '{name}' not known; use one of {', '.join(ATOM_ARRAYS)}")
        p = self.lib.lammps_extract_atom(self.ptr, name.encode())
        if not p:
            raise EngineError(f"LIGGGHTS has no per-atom array '{name}' in this atom style")
        ctype, cols = ATOM_ARRAYS[name]
        return self._view(p, ctype, cols, self.nlocal())

    def fix_view(self, fix_id: str, cols: int) -> np.ndarray:
        """A live view of a per-atom fix array (e.g. `fix property/atom ... vector`), storage order."""
        p = self.lib.lammps_extract_fix(self.ptr, fix_id.encode(), 1, 2 if cols > 1 else 1, 0, 0)
        if not p:
            raise EngineError(f"fix '{fix_id}' has no per-atom {'array' if cols > 1 else 'vector'}")
        return self._view(p, "double", cols, self.nlocal())

    def order(self) -> np.ndarray:
        return np.argsort(self.atom_view("id"), kind="stable")

    # -- operations (name -> method); each returns something picklable
    def op_command(self, lines):
        for line in lines:
            self.last = line
            self.lib.lammps_command(self.ptr, line.encode())

    def op_file(self, path):
        self.last = f"(file {path})"
        self.lib.lammps_file(self.ptr, str(path).encode())

    def op_run(self, steps, pre=True, post=True):
        self.op_command([f"run {int(steps)}" + ("" if pre else " pre no") + ("" if post else " post no")])

    def op_natoms(self):
        return int(self.lib.lammps_get_natoms(self.ptr))

    def op_global(self, name):
        if name in ("boxlo", "boxhi"):  # this version has only boxxlo, boxxhi, ...
            return [self.op_global(f"box{a}{name[3:]}") for a in "xyz"]
        p = self.lib.lammps_extract_global(self.ptr, name.encode())
        if not p:
            raise EngineError(f"LIGGGHTS has no global '{name}'")
        if name in ("dt",) or name.startswith("box"):
            return ctypes.cast(p, ctypes.POINTER(ctypes.c_double))[0]
        if name in ("ntimestep",):
            return int(ctypes.cast(p, ctypes.POINTER(ctypes.c_int64))[0])
        return int(ctypes.cast(p, ctypes.POINTER(ctypes.c_int))[0])

    def op_gather(self, names, fixes=None):
        """Copies of per-atom arrays sorted by id; `fixes` maps a fix id to its column count."""
        idx = self.order()
        out = {name: np.array(self.atom_view(name)[idx]) for name in names}
        for fix_id, cols in (fixes or {}).items():
            out[f"f_{fix_id}"] = np.array(self.fix_view(fix_id, cols)[idx])
        return out

    def op_scatter_fix(self, fix_id, values):
        values = np.asarray(values, float)
        cols = values.shape[1] if values.ndim == 2 else 1
        view = self.fix_view(fix_id, cols)
        if len(view) != len(values):
            raise EngineError(f"scatter to fix '{fix_id}': {len(values)} rows for {len(view)} atoms")
        view[self.order()] = values

    def op_scatter(self, name, values):
        view = self.atom_view(name)
        values = np.asarray(values, view.dtype)
        if view.shape != values.shape:
            raise EngineError(f"scatter '{name}': shape {values.shape} for atoms of shape {view.shape}")
        view[self.order()] = values

    def op_close(self):
        self.lib.lammps_close(self.ptr)
        self.ptr = ctypes.c_void_p()


def _worker(conn, path, args):
    try:
        handle = _Handle(path, args)
        conn.send(("ok", None))
    except Exception as exc:  # noqa: BLE001 - every failure goes back to the caller
        conn.send(("error", str(exc)))
        return
    handle.last = ""
    while True:
        try:
            batch = conn.recv()
        except EOFError:
            break
        results = []
        try:
            for op, args_, kwargs in batch:
                results.append(getattr(handle, f"op_{op}")(*args_, **kwargs))
            conn.send(("ok", results))
        except Exception as exc:  # noqa: BLE001
            msg = str(exc) if isinstance(exc, EngineError) else f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
            conn.send(("error", msg))
        if batch and batch[-1][0] == "close":
            break
    conn.close()
    os._exit(0)  # skip interpreter teardown (MPI is left initialised by LIGGGHTS)


# ----------------------------------------------------------------------------- caller side

def _die_with_caller() -> None:
    """In the worker before exec. Its own session: a signal to the caller's process group (the
    runner's SIGTERM, scancel, Ctrl-C) reaches only the caller, which can then stop at a step it can
    restart from. SIGKILL when the caller dies (Linux PR_SET_PDEATHSIG), so no worker outlives it."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1


def _error_line(*paths: Path) -> str:
    """LIGGGHTS's ERROR line (with the next line, which often names the offending command)."""
    for path in paths:
        try:
            lines = path.read_text(errors="replace").splitlines()
        except OSError:
            continue
        for i, line in enumerate(lines):
            if line.lstrip().startswith("ERROR"):
                return line.strip()
    return ""


class Library:
    """One LIGGGHTS instance in a worker process. Use as a context manager; every method blocks.

    `workdir` is the worker's cwd (relative paths in commands resolve there); the log and screen
    output go to `log` and `screen` in it. `library` defaults to $GRANUFLOW_LIBLIGGGHTS or
    libliggghts.so.3.
    """

    def __init__(self, workdir: str | Path, *, log: str = "log.liggghts", screen: str = "screen.txt",
                 library: str | None = None, timeout: float | None = None):
        self.workdir = Path(workdir).resolve()
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.log_path, self.screen_path = self.workdir / log, self.workdir / screen
        self.timeout = timeout
        self._last = ""
        path = library or os.environ.get("GRANUFLOW_LIBLIGGGHTS") or LIBRARY
        parent, child = socket.socketpair()
        args = ["-log", log, "-screen", screen, "-echo", "none"]
        self._worker_out = open(self.workdir / "worker.txt", "w")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "granuflow.engine.library", str(child.fileno()), path, *args],
            cwd=self.workdir, pass_fds=(child.fileno(),), stdin=subprocess.DEVNULL,
            stdout=self._worker_out, stderr=subprocess.STDOUT, start_new_session=True, preexec_fn=_die_with_caller)
        child.close()
        self._conn = Connection(parent.detach())
        self._receive("open")

    # -- plumbing
    def _receive(self, what: str):
        try:
            if self.timeout is not None and not self._conn.poll(self.timeout):
                self._proc.kill()
                raise EngineError(f"LIGGGHTS worker did not answer `{what}` within {self.timeout} s; killed")
            status, payload = self._conn.recv()
        except (EOFError, ConnectionResetError, BrokenPipeError):
            try:
                self._proc.wait(5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
            line = _error_line(self.screen_path, self.log_path)
            code = self._proc.poll()
            raise EngineError(f"LIGGGHTS stopped (worker exit {code}) in `{what}`: "
                              f"{line or 'no ERROR line in ' + str(self.log_path)}") from None
        if status == "error":
            raise EngineError(f"LIGGGHTS library call `{what}` failed: {payload}")
        return payload

    def call(self, batch: list[tuple[str, tuple, dict]]) -> list:
        """Run a batch of (operation, args, kwargs) in the worker with one round trip."""
        if not self.alive:
            raise EngineError("LIGGGHTS worker is not running (closed or failed earlier)")
        op, args, _ = batch[0]
        what = args[0][-1] if op == "command" else " ".join([op, *(str(a) for a in args if isinstance(a, (str, int)))])
        try:
            self._conn.send(batch)
        except (BrokenPipeError, OSError):
            pass  # the worker died: _receive reports why
        return self._receive(what)

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    # -- the API
    def command(self, line: str) -> None:
        self.call([("command", ([line],), {})])

    def commands(self, lines) -> None:
        """Several commands; a failure names the command LIGGGHTS refused."""
        lines = [ln for ln in (s.strip() for s in (lines.splitlines() if isinstance(lines, str) else lines))
                 if ln and not ln.startswith("#")]
        for line in lines:  # one at a time, so the error names its command
            self.call([("command", ([line],), {})])

    def file(self, path: str | Path) -> None:
        self.call([("file", (str(path),), {})])

    def run(self, steps: int, *, pre: bool = True, post: bool = True) -> None:
        """`run steps [pre no] [post no]`: `pre no` skips the setup (~9 ms at 7200 atoms) after the first run."""
        self.call([("run", (steps,), {"pre": pre, "post": post})])

    def natoms(self) -> int:
        return self.call([("natoms", (), {})])[0]

    def get_global(self, name: str):
        """nlocal, ntimestep, dt, boxlo, boxhi."""
        return self.call([("global", (name,), {})])[0]

    def gather(self, names, fixes: dict[str, int] | None = None) -> dict[str, np.ndarray]:
        """Per-atom arrays (ATOM_ARRAYS names; `fixes`: fix id -> columns, returned as f_<id>), sorted by id."""
        return self.call([("gather", (list(names),), {"fixes": fixes})])[0]

    def scatter_fix(self, fix_id: str, values) -> None:
        """Write a per-atom `fix property/atom` array, rows sorted by atom id."""
        self.call([("scatter_fix", (fix_id, np.asarray(values, float)), {})])

    def scatter(self, name: str, values) -> None:
        """Write a per-atom array (e.g. v), rows sorted by atom id. Not a force: `f` is recomputed every step."""
        self.call([("scatter", (name, values), {})])

    def close(self) -> None:
        if self.alive:
            try:
                self._conn.send([("close", (), {})])
                self._conn.poll(10)
            except (BrokenPipeError, OSError):
                pass
            try:
                self._proc.wait(10)
            except subprocess.TimeoutExpired:
                pass
        if self.alive:
            self._proc.kill()
            self._proc.wait()
        self._conn.close()
        self._worker_out.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


if __name__ == "__main__":  # the worker: python -m granuflow.engine.library FD LIBRARY ARGS...
    _worker(Connection(int(sys.argv[1])), sys.argv[2], sys.argv[3:])

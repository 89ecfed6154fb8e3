"""The workflow's job server: Python, NumPy, Numba, VTK, matplotlib and the scenes' kernels
loaded once, and every local job a fork of that process.

A workflow job is a fresh ``python -m volpipe.cli ...`` process. Before its work it imports
NumPy and Numba, loads its kernels from Numba's cache and, for figures and comparisons,
matplotlib, SciPy and VTK: 0.5-1.5 s per job, paid 168 times by the default config (its
render kernels take 0.1-1 s). The job server pays that once per workflow run:

- :func:`serve` (``volpipe workflow serve``, started by ``volpipe workflow run`` and so by
  ``scripts/run.sh``) imports what the job commands use, renders each of the config's
  scenes once at 16x16 (:func:`volpipe.warmup.warmup`: the kernels are then loaded in this
  process), then binds a Unix socket and waits; :class:`started` returns once it is bound.
- Each job's ``volpipe`` command line (:func:`volpipe.cli.program`) finds the server in its
  environment (``VOLPIPE_JOB_SERVER``, ``VOLPIPE_JOB_TOKEN``) and :func:`forward` s its
  arguments, working directory, environment and standard streams (file descriptors, over
  the socket) to it. The server forks; the child takes the job's streams, directory and
  environment and runs the command as the job's own process would (:func:`volpipe.cli.main`),
  then reports its exit status, which the job process exits with.

So every job is still its own process (its own memory, exit status, log and failure), started
in milliseconds instead of seconds. Outputs are byte for byte those of a job run without the
server (``tests/test_jobserver.py``). Without a server in the environment, or when it cannot
be reached or refuses the request, the command runs in its own process as before; on a
cluster the jobs run on other nodes and never see the socket.

Access: the socket lives in a directory only the user can enter (mode 0700) and is itself
0600; the server accepts connections only from its own user (``SO_PEERCRED``) and runs a
request only with the session token it was started with (compared in constant time). It
listens on no network port.

A job killed by Snakemake (the job process ends) makes the server's child stop as well: it
watches the connection and interrupts the command when the job process goes away, so no
output appears after Snakemake gave the job up. The server exits when the process that
started it does.
"""
from __future__ import annotations

import array
import hmac
import json
import os
import signal
import socket
import struct
import sys
import threading

__all__ = ["forward", "serve", "started", "ENV_SOCKET", "ENV_TOKEN"]

ENV_SOCKET = "VOLPIPE_JOB_SERVER"
ENV_TOKEN = "VOLPIPE_JOB_TOKEN"
READY_TIMEOUT_S = 900.0  # longest wait for the server's preload (an empty Numba cache)
REQUEST_TIMEOUT_S = 30.0  # for a connected client to send its whole request
MAX_REQUEST = 1 << 22  # bytes of one request (argv, cwd, environment); a job spec is ~2 kB
_LEN = struct.Struct("!I")
_STATUS = struct.Struct("!i")
_ACCEPTED = b"A"
_STDIO = (0, 1, 2)
# What the job commands import, loaded once by the server (each is optional: a missing
# extra only means the jobs that need it import it themselves, and fail there if absent).
PRELOAD = ("numpy", "numba", "yaml", "jsonschema", "tqdm", "OpenImageIO",
           "volpipe.render.api", "volpipe.io", "volpipe.io.images", "volpipe.workflow.stages",
           "volpipe.workflow.figures", "volpipe.report.compose", "volpipe.report.legend",
           "volpipe.report.html", "volpipe.metrics", "skimage.metrics", "matplotlib",
           "matplotlib.figure", "matplotlib.backends.backend_agg",
           "matplotlib.backends.backend_pdf", "volpipe.peers.vtkrender",
           "vtkmodules.vtkRenderingOpenGL2", "vtkmodules.vtkRenderingVolumeOpenGL2",
           "vtkmodules.vtkRenderingVolume", "imageio_ffmpeg")


def _recv_exact(sock: socket.socket, n: int) -> bytes | None:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            return None
        buf += chunk
    return bytes(buf)


def forward(argv: list[str]) -> int | None:
    """Run a ``volpipe`` command line through the job server named by the environment.

    Parameters
    ----------
    argv : list of str
        The arguments (without the program name).

    Returns
    -------
    int or None
        The command's exit status; ``None`` when no server is configured, none answers
        at the socket, or it refused the request (the caller then runs the command
        itself).
    """
    path, token = os.environ.get(ENV_SOCKET), os.environ.get(ENV_TOKEN)
    if not path or not token:
        return None
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.settimeout(10.0)  # the server is started before the jobs: a short wait at most
        sock.connect(path)
        payload = json.dumps({"token": token, "argv": list(argv), "cwd": os.getcwd(),
                              "env": dict(os.environ)}).encode()
        data = _LEN.pack(len(payload)) + payload
        fds = array.array("i", _STDIO)
        sent = sock.sendmsg([data], [(socket.SOL_SOCKET, socket.SCM_RIGHTS, fds)])
        sock.sendall(data[sent:])
        if sock.recv(1) != _ACCEPTED:
            sock.close()
            return None
    except OSError:
        sock.close()
        return None
    # From here the command runs in the server's child, on this process's streams; wait
    # for its status as long as it takes (Snakemake's own limits end this process).
    sock.settimeout(None)
    status = _recv_exact(sock, _STATUS.size)
    sock.close()
    if status is None:
        print("volpipe: the job server's process for this job ended without an exit status "
              "(killed?)", file=sys.stderr)
        return 1
    return _STATUS.unpack(status)[0]


def _load_request(conn: socket.socket, token: str):
    """The request and the job's stream descriptors, or None for a bad or unauthorised one."""
    fds = array.array("i")
    msg, anc, _flags, _addr = conn.recvmsg(_LEN.size, socket.CMSG_SPACE(len(_STDIO) * fds.itemsize))
    for level, kind, data in anc:
        if level == socket.SOL_SOCKET and kind == socket.SCM_RIGHTS:
            fds.frombytes(data[:len(data) - len(data) % fds.itemsize])
    if len(msg) < _LEN.size:
        msg += _recv_exact(conn, _LEN.size - len(msg)) or b""
    if len(msg) != _LEN.size or len(fds) != len(_STDIO):
        return None
    n = _LEN.unpack(msg)[0]
    body = _recv_exact(conn, n) if 0 < n <= MAX_REQUEST else None
    try:
        req = json.loads(body) if body else None
    except ValueError:
        req = None
    ok = (isinstance(req, dict) and isinstance(req.get("token"), str)
          and hmac.compare_digest(req["token"].encode(), token.encode())
          and isinstance(req.get("argv"), list) and all(isinstance(a, str) for a in req["argv"])
          and isinstance(req.get("cwd"), str) and isinstance(req.get("env"), dict))
    if not ok:
        for fd in fds:
            os.close(fd)
        return None
    return req, list(fds)


def _watch(conn: socket.socket, state: dict) -> None:
    """Interrupt the command when the job process goes away (its end of the socket closes)."""
    import _thread
    try:
        conn.recv(1)
    except OSError:
        pass
    if not state["done"]:
        _thread.interrupt_main()
        # A command that does not stop within 10 s is ended.
        timer = threading.Timer(10.0, os._exit, args=(143,))
        timer.daemon = True
        timer.start()


def _run_child(conn: socket.socket, token: str, state: dict, run) -> int:
    """In the forked child: take the job's streams, directory and environment, run it."""
    conn.settimeout(REQUEST_TIMEOUT_S)  # a client that connects and sends nothing is dropped
    try:
        loaded = _load_request(conn, token)
    except OSError:  # including the timeout
        loaded = None
    if loaded is None:
        return 2
    conn.settimeout(None)
    req, fds = loaded
    for fd, std in zip(fds, _STDIO):
        os.dup2(fd, std)
        os.close(fd)
    os.chdir(req["cwd"])
    os.environ.clear()
    os.environ.update({str(k): str(v) for k, v in req["env"].items()})
    if "numba" in sys.modules and os.environ.get("NUMBA_NUM_THREADS", "").isdigit():
        # Numba read it when the server imported it; the renderer's threads follow it.
        sys.modules["numba"].config.NUMBA_NUM_THREADS = int(os.environ["NUMBA_NUM_THREADS"])
    sys.argv = ["volpipe", *req["argv"]]
    conn.sendall(_ACCEPTED)
    state["accepted"] = True
    threading.Thread(target=_watch, args=(conn, state), daemon=True).start()
    try:
        return int(run(req["argv"]) or 0)
    except SystemExit as exc:  # argparse errors and explicit exits
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except KeyboardInterrupt:
        print("volpipe: interrupted (the job process ended)", file=sys.stderr)
        return 130


def _child(conn: socket.socket, listener: socket.socket, token: str, run) -> None:
    """Run one job in this forked child and end the process (never returns): the exit
    handlers and the streams are done before the status goes back, so the job's log is
    complete when the job process exits."""
    status, state = 1, {"done": False, "accepted": False}
    try:
        listener.close()
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)  # the job's own subprocesses are waited for
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        status = _run_child(conn, token, state, run)
    except BaseException:  # noqa: BLE001 - reported on the job's own stderr, then exit 1
        import traceback
        traceback.print_exc()
        status = 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # no interrupt past this point
        state["done"] = True
        try:
            from .startup import run_exit_steps
            run_exit_steps()  # as volpipe.startup.end_process, before the status goes back
        except BaseException:  # noqa: BLE001 - the status is still sent, the child still ends
            pass
        if state["accepted"]:
            try:
                conn.sendall(_STATUS.pack(status))
            except OSError:
                pass
        os._exit(status)


def _preload(config: str | None) -> list[str]:
    """Import :data:`PRELOAD` and load the config's kernels; returns what could not load."""
    import importlib
    missing = []
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if config:
        from .warmup import warmup
        from .workflow import plan
        from .workflow.config import load_config
        cfg = load_config(config)
        # No parallel kernel: its first call starts Numba's threading layer (OpenMP),
        # which does not survive a fork. The jobs that need one start it in their process.
        warmup({s: plan.scene_base(cfg, s) for s in cfg["scenes"]}, parallel=False)
    if "numba" in sys.modules:
        try:
            sys.modules["numba"].threading_layer()
            raise RuntimeError("job server: Numba's threading layer started while preloading; "
                               "forked jobs could hang in it")
        except ValueError:
            pass  # not started: as it must be
    return missing


def serve(path: str, token: str, *, run, config: str | None = None) -> None:
    """Serve jobs at the Unix socket ``path`` until the parent process ends or SIGTERM.

    Parameters
    ----------
    path : str
        Socket path, in a directory only this user can enter; created 0600, removed at exit.
    token : str
        The session token requests must carry.
    run : callable
        ``run(argv) -> int``, what each forked child runs on the job's arguments (the
        command line's :func:`volpipe.cli.main`, handed in by ``volpipe workflow serve``).
    config : str, optional
        A workflow config whose scenes' kernels are loaded before the first job.

    Raises
    ------
    ValueError
        An empty token, or a socket path that exists or whose directory others can enter.
    """
    from .startup import lean_process
    if not token:
        raise ValueError(f"{ENV_TOKEN}: empty; the job server needs a session token")
    d = os.path.dirname(os.path.abspath(path))
    if os.stat(d).st_mode & 0o077:
        raise ValueError(f"{ENV_SOCKET}: directory {d!r} is open to other users "
                         f"(mode {os.stat(d).st_mode & 0o777:o}); expected 0700")
    if os.path.exists(path):
        raise ValueError(f"{ENV_SOCKET}: {path!r} exists; expected a new socket path")
    parent = os.getppid()
    stop, served = [], 0
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    lean_process()
    # Preloaded first, then bound: the socket appears when the server is ready (started()
    # waits for it), so no job waits on a server that is still compiling kernels.
    missing = _preload(config)
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    old = os.umask(0o177)
    try:
        listener.bind(path)
    finally:
        os.umask(old)
    listener.listen(64)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # the children are reaped by the kernel
    try:
        print(f"volpipe job server: ready at {path}"
              + (f" (not preloaded: {', '.join(missing)})" if missing else ""),
              file=sys.stderr, flush=True)
        listener.settimeout(1.0)
        while not stop and os.getppid() == parent:
            try:
                conn, _ = listener.accept()
            except (socket.timeout, InterruptedError):
                continue
            conn.settimeout(None)
            uid = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                                      struct.calcsize("3i")))[1]
            if uid != os.getuid():
                conn.close()
                continue
            sys.stdout.flush()
            sys.stderr.flush()
            if os.fork() == 0:
                try:
                    _child(conn, listener, token, run)
                finally:
                    os._exit(1)  # a child never returns to this loop
            served += 1
            conn.close()
    finally:
        listener.close()
        print(f"volpipe job server: served {served} job(s)", file=sys.stderr, flush=True)
        try:
            os.unlink(path)
        except OSError:
            pass


class started:
    """Context manager: a job server for ``config`` in a private directory, and the
    environment that sends a command's jobs to it.

    Parameters
    ----------
    config : str, optional
        Workflow config whose scenes' kernels the server loads first.
    log : path-like, optional
        File for the server's own messages (ready, jobs served); default: this process's
        standard error.

    Examples
    --------
    >>> with started("configs/default.yaml") as env:          # doctest: +SKIP
    ...     subprocess.call(["snakemake", ...], env=env)
    """

    def __init__(self, config: str | None = None, *, log=None):
        self.config = config
        self.log = log
        self.proc = None
        self.dir = None

    def __enter__(self) -> dict:
        import secrets
        import subprocess
        import tempfile
        self.dir = tempfile.mkdtemp(prefix="volpipe-jobs-")  # mode 0700
        env = dict(os.environ)
        env[ENV_SOCKET] = os.path.join(self.dir, "socket")
        env[ENV_TOKEN] = secrets.token_hex(16)
        cmd = [sys.executable, "-m", "volpipe.cli", "workflow", "serve"]
        if self.config:
            cmd += ["--config", self.config]
        err = open(self.log, "ab") if self.log else None
        try:
            self.proc = subprocess.Popen(cmd, env=env, stderr=err)
        finally:
            if err:
                err.close()
        # The socket appears once the server has preloaded (seconds; longer while it
        # compiles a config's kernels into an empty cache). Waited for, so that the jobs
        # find it; if it never comes, they run in their own processes.
        import time
        t0 = time.monotonic()
        while not os.path.exists(env[ENV_SOCKET]) and self.proc.poll() is None \
                and time.monotonic() - t0 < READY_TIMEOUT_S:
            time.sleep(0.02)
        return env

    def __exit__(self, *exc) -> None:
        import shutil
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except Exception:  # noqa: BLE001 - a server that hangs is killed
                self.proc.kill()
                self.proc.wait()
        if self.dir:
            shutil.rmtree(self.dir, ignore_errors=True)

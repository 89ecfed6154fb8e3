"""The workflow's job server (volpipe/jobserver.py): commands forked from it give the same
outputs, streams and exit statuses as fresh processes, and it serves only its own user with
its own token."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from volpipe import jobserver
from volpipe.jobserver import ENV_SOCKET, ENV_TOKEN, started

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "configs" / "scenes" / "water_asteroid.yaml"


@pytest.fixture(scope="module")
def tiny_vti(tmp_path_factory):
    from volpipe.synth import write_run
    (vti,) = write_run(tmp_path_factory.mktemp("in"), run="yA31", resolution=12,
                       timesteps=[20000], fields=["v02", "v03"], progress=False)
    return vti


@pytest.fixture(scope="module")
def server():
    """A job server without a config (no kernels preloaded) and the environment naming it."""
    env = {k: v for k, v in os.environ.items() if k not in (ENV_SOCKET, ENV_TOKEN)}
    with started(None) as srv_env:
        path = srv_env[ENV_SOCKET]
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # ready: a forwarded command runs in it
            if _forward_ok(srv_env):
                break
            time.sleep(0.2)
        else:
            pytest.fail("the job server did not become ready in 120 s")
        yield {**env, ENV_SOCKET: path, ENV_TOKEN: srv_env[ENV_TOKEN]}


def _forward_ok(env) -> bool:
    code = ("import os, sys; from volpipe.jobserver import forward; "
            "sys.exit(0 if forward(['--version']) == 0 else 3)")
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT,
                          capture_output=True, timeout=60).returncode == 0


def _cli(args, env, cwd=ROOT, **kw):
    return subprocess.run([sys.executable, "-m", "volpipe.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=600, **kw)


def _plain_env():
    return {k: v for k, v in os.environ.items() if k not in (ENV_SOCKET, ENV_TOKEN)}


def _served_pids(env) -> set[int]:
    """PIDs of the processes the server forked (its children)."""
    out = subprocess.run(["ps", "-eo", "pid=,ppid=,args="], capture_output=True, text=True).stdout
    servers = {int(p) for p, _pp, *a in (ln.split(None, 2) for ln in out.splitlines())
               if a and "workflow serve" in a[0]}
    return {int(p) for p, pp, *_ in (ln.split(None, 2) for ln in out.splitlines())
            if int(pp) in servers}


def test_a_forwarded_command_matches_a_fresh_process(server, tiny_vti, tmp_path):
    # The same stdout, stderr and exit status; the command really ran in the server's child
    # (its parent is the server, not the job process).
    fresh = _cli(["info", tiny_vti], _plain_env())
    served = _cli(["info", tiny_vti], server)
    assert (served.returncode, served.stdout, served.stderr) == \
        (fresh.returncode, fresh.stdout, fresh.stderr)
    assert fresh.returncode == 0 and "v02" in fresh.stdout
    probe = ("import os, sys\nfrom volpipe.cli import program\n"
             "sys.argv = ['volpipe', 'info', sys.argv[1]]\nprogram()")
    res = subprocess.run([sys.executable, "-c", probe, str(tiny_vti)], env=server, cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and res.stdout == fresh.stdout
    # Errors: one line on stderr and status 2, both ways.
    bad_fresh = _cli(["info", tmp_path / "missing.vti"], _plain_env())
    bad_served = _cli(["info", tmp_path / "missing.vti"], server)
    assert bad_fresh.returncode == bad_served.returncode == 2
    assert bad_served.stderr == bad_fresh.stderr and "volpipe info: error:" in bad_served.stderr


def test_a_render_through_the_server_is_bit_identical(server, tiny_vti, tmp_path):
    # In another working directory (relative paths), with NUMBA_NUM_THREADS from the job.
    outs = {}
    for name, env in (("fresh", _plain_env()), ("served", server)):
        d = tmp_path / name
        d.mkdir()
        res = _cli(["render", SCENE, tiny_vti, "--out", "f.png", "--exr", "f.exr",
                    "--set", "image.width=48", "--set", "image.height=40"],
                   {**env, "NUMBA_NUM_THREADS": "1"}, cwd=d)
        assert res.returncode == 0, res.stderr[-2000:]
        outs[name] = ((d / "f.png").read_bytes(), (d / "f.exr").read_bytes())
    assert outs["served"] == outs["fresh"]


def test_a_job_written_to_a_log_file_through_its_streams(server, tiny_vti, tmp_path):
    # Snakemake's `cmd > log 2>&1`: the server's child writes to the job's own descriptors.
    log = tmp_path / "job.log"
    with open(log, "w") as fh:
        res = subprocess.run([sys.executable, "-m", "volpipe.cli", "info", str(tiny_vti)],
                             stdout=fh, stderr=subprocess.STDOUT, cwd=ROOT, env=server,
                             timeout=600)
    assert res.returncode == 0
    assert log.read_text() == _cli(["info", tiny_vti], _plain_env()).stdout


def test_a_wrong_token_is_refused(server):
    code = ("import sys; from volpipe.jobserver import forward; "
            "r = forward(['--version']); print(repr(r))")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, env={**server, ENV_TOKEN: "0" * 32}, timeout=60)
    # refused: the caller is told to run the command itself (and the server ran nothing)
    assert res.returncode == 0 and res.stdout.strip() == "None"
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, env={**server, ENV_SOCKET: server[ENV_SOCKET] + ".none"},
                         timeout=60)
    assert res.stdout.strip() == "None"  # no server at that path: run locally
    # The socket is the user's alone.
    assert os.stat(server[ENV_SOCKET]).st_mode & 0o777 == 0o600
    assert os.stat(os.path.dirname(server[ENV_SOCKET])).st_mode & 0o777 == 0o700


def test_a_malformed_request_is_dropped_and_the_server_stays_up(server):
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(30)
        s.connect(server[ENV_SOCKET])
        s.sendall(b"\xff\xff\xff\xffnot json at all")  # no descriptors, absurd length
        try:
            answer = s.recv(1)
        except ConnectionResetError:  # closed with the junk unread
            answer = b""
        assert answer == b""  # closed without an answer
    assert _forward_ok(server)


def test_serve_refuses_an_open_directory_and_an_empty_token(tmp_path):
    open_dir = tmp_path / "open"
    open_dir.mkdir()
    open_dir.chmod(0o755)
    with pytest.raises(ValueError, match="open to other users"):
        jobserver.serve(str(open_dir / "socket"), "token", run=None)
    with pytest.raises(ValueError, match="empty"):
        jobserver.serve(str(tmp_path / "socket"), "", run=None)


def test_killing_the_job_process_stops_its_command(server, tmp_path):
    # A synth at 160³ takes seconds; the job process is killed after the command started,
    # and the server's child stops without writing the output.
    out = tmp_path / "syn"
    before = _served_pids(server)
    proc = subprocess.Popen([sys.executable, "-m", "volpipe.cli", "workflow", "synth",
                             "--model", "yA31", "--resolution", "160", "--timestep", "20000",
                             "--out", str(out)], cwd=ROOT, env=server,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (_served_pids(server) - before):
        time.sleep(0.05)
    child = _served_pids(server) - before
    assert child, "the command did not start in the server"
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and (_served_pids(server) & child):
        time.sleep(0.1)
    assert not (_served_pids(server) & child), "the server's child outlived its job"
    assert not (out.exists() and list(out.glob("*.vti")))

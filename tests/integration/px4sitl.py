"""PX4 in the loop: the PX4 v1.15.4 SITL kit (SIH quadrotor + Micro XRCE-DDS
Agent v2.3.0, see its README.md) started from a test.

    with Px4Sitl({"EKF2_EV_CTRL": 15}, domain_id=101) as px4:
        px4.listener("estimator_status_flags")   # one uORB sample as a dict
        px4.param_show("EKF2_EV_CTRL")
        px4.commander("check")
        px4.dds_read(["vehicle_local_position"])  # the kit's tools/px4_dds_read.py --json
        px4.idl_type("VehicleLocalPosition")     # Cyclone DDS type built from the kit's msg/

Where the kit is: $INS_GPS_SIM_PX4_KIT, else `<repo>/../shared/px4-sitl` (in
CI a read-only copy of the shared folder beside the clone; for a git worktree
under /work the same folder). A missing kit is an error, never a skip: the PX4
tests are part of the suite.

The kit's run.sh starts PX4 and the agent in the *current* network namespace,
so the caller must already be in a loopback-only one (tests/integration/run.sh
puts the whole pytest session in one); `Px4Sitl` refuses to start otherwise.

Everything the run writes is in one private temp dir, removed by `stop()`:
run.sh's workdir (`-w`, PX4's rootfs, px4.log, agent.log) and, if needed, a
"view" of the kit (below). On a failure the tails of px4.log and agent.log go
into the exception text before the dir is removed. PX4 itself keeps its lock
and client socket at /tmp/px4_lock-N and /tmp/px4-sock-N (N = instance,
`-i auto` picks a free one); `stop()` removes those of its own instance if
PX4 leaves them.

The kit view: a copy that went through a tool that does not keep symlinks
has each of its 85 symlinks (bin/px4-* -> px4, the agent's .so chain) as a
small text file holding the link target. PX4's client commands (bin/px4-*)
and the agent's library then do not work. If the kit is like that, the view
rebuilds it with real symlinks in the temp dir (symlinks to the kit's files,
nothing copied but run.sh's directory layout); a kit with real symlinks is
used in place.
"""
from __future__ import annotations

import atexit
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
READY_TIMEOUT_S = 150.0


class Px4KitError(AssertionError):
    pass


def kit_dir() -> Path:
    """The kit: $INS_GPS_SIM_PX4_KIT, else <repo>/../shared/px4-sitl. Raises if missing."""
    env = os.environ.get("INS_GPS_SIM_PX4_KIT")
    d = Path(env) if env else REPO.parent / "shared" / "px4-sitl"
    if not (d / "run.sh").is_file() or not (d / "bin" / "px4").is_file():
        raise Px4KitError(
            f"PX4 SITL kit not found at {d} (want run.sh and bin/px4; set INS_GPS_SIM_PX4_KIT "
            "to the px4-sitl folder)")
    return d.resolve()


def _flattened_link(p: Path) -> str | None:
    """The target if `p` is a symlink flattened into a small text file naming a sibling."""
    if p.is_symlink() or not p.is_file() or p.stat().st_size > 255:
        return None
    try:
        text = p.read_text().strip()
    except (UnicodeDecodeError, OSError):
        return None
    if text and "\n" not in text and "/" not in text and (p.parent / text).exists():
        return text
    return None


def _kit_needs_view(kit: Path) -> bool:
    return any(_flattened_link(p) for p in [kit / "bin" / "px4-param", *(kit / "agent" / "lib").glob("*.so*")])


def _make_view(kit: Path, view: Path) -> None:
    """A tree like the kit, of symlinks to its files, with flattened symlinks made real."""
    view.mkdir()
    for top in ("etc", "msg", "tools", "patches", "LICENSES", "README.md", "run.sh"):
        if (kit / top).exists():
            (view / top).symlink_to(kit / top)
    for sub in ("bin", "agent/bin", "agent/lib"):
        (view / sub).mkdir(parents=True)
        for p in sorted((kit / sub).iterdir()):
            target = _flattened_link(p)
            (view / sub / p.name).symlink_to(target if target else p)


def in_loopback_netns() -> bool:
    """True if this network namespace has no interface but lo (/proc/net/dev is per namespace)."""
    try:
        lines = Path("/proc/net/dev").read_text().splitlines()[2:]
    except OSError:
        return False
    names = [ln.split(":", 1)[0].strip() for ln in lines]
    return names == ["lo"]


_VALUE = re.compile(r"^\s+([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?: (.*)$")


def _parse_scalar(s: str):
    s = s.strip()
    # "timestamp: 123 (0.004 seconds ago)", "timestamp_sample: 120 (3000 us before timestamp)"
    m = re.match(r"^(-?\d+) \(.*\)$", s)
    if m:
        return int(m.group(1))
    if s in ("True", "False"):
        return s == "True"
    for conv in (int, float):
        try:
            return conv(s)
        except ValueError:
            pass
    if s.lower() in ("nan", "-nan"):
        return float("nan")
    return s


def parse_listener(text: str) -> list[dict]:
    """px4-listener output -> one dict per printed sample ("field: value" lines;
    "name: [a, b, c]" lists; timestamps "t (x seconds ago)" -> int)."""
    samples: list[dict] = []
    cur: dict | None = None
    for line in text.splitlines():
        if line.startswith("TOPIC:"):
            continue
        if re.match(r"^\s*[a-z_0-9]+(\s+\d+)?$", line) and not line.startswith("    "):
            cur = {}
            samples.append(cur)
            continue
        m = _VALUE.match(line)
        if not m:
            continue
        if cur is None:
            cur = {}
            samples.append(cur)
        key, _, val = m.groups()
        val = val.strip()
        if val.startswith("[") and val.endswith("]"):
            cur[key] = [_parse_scalar(x) for x in val[1:-1].split(",") if x.strip()]
        else:
            cur[key] = _parse_scalar(val)
    return [s for s in samples if s]


class Px4Sitl:
    """One PX4 SITL run (PX4 + agent) of the kit, in this network namespace."""

    def __init__(self, params: dict | None = None, domain_id: int = 0, extra_args: list[str] | None = None,
                 ulog: bool = False, ready_timeout_s: float = READY_TIMEOUT_S):
        self.params = dict(params or {})
        self.domain_id = domain_id
        self.extra_args = list(extra_args or [])
        self.ulog = ulog
        self.ready_timeout_s = ready_timeout_s
        self.kit = kit_dir()
        self.tmp: Path | None = None
        self.proc: subprocess.Popen | None = None
        self.instance: int | None = None
        self.ready: dict = {}
        self.boot_s: float | None = None
        self.t_start_mono: float | None = None

    # -- life cycle

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()
        return False

    @property
    def dir(self) -> Path:
        """The kit as used: the view if one was needed, else the kit itself."""
        assert self.tmp is not None
        v = self.tmp / "kit"
        return v if v.exists() else self.kit

    @property
    def bin(self) -> Path:
        return self.dir / "bin"

    @property
    def workdir(self) -> Path:
        assert self.tmp is not None
        return self.tmp / "work"

    def start(self):
        if not in_loopback_netns():
            raise Px4KitError("not in a loopback-only network namespace: run through tests/integration/run.sh")
        self.tmp = Path(tempfile.mkdtemp(prefix="ins_gps_sim_px4_"))
        try:
            if _kit_needs_view(self.kit):
                _make_view(self.kit, self.tmp / "kit")
            args = [str(self.dir / "run.sh"), "-i", "auto", "-w", str(self.workdir),
                    "--ready-file", str(self.tmp / "ready"), "--timeout", str(int(self.ready_timeout_s))]
            if not self.ulog:
                args.append("--no-ulog")
            for k, v in self.params.items():
                args += ["-p", f"{k}={v}"]
            args += self.extra_args
            env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id))
            self.log_path = self.tmp / "run.log"
            self._log = open(self.log_path, "w")
            self.t_start_mono = time.monotonic()
            atexit.register(self.stop, check=False)  # a script that dies without stop()
            self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, env=env,
                                         stdin=subprocess.DEVNULL, start_new_session=True)
            deadline = time.monotonic() + self.ready_timeout_s + 10
            ready = self.tmp / "ready"
            while True:
                if ready.exists() and ready.stat().st_size > 0:
                    break
                if self.proc.poll() is not None:
                    raise Px4KitError(f"PX4 SITL exited ({self.proc.returncode}) before READY:\n{self.logs()}")
                if time.monotonic() > deadline:
                    raise Px4KitError(f"PX4 SITL not READY within {self.ready_timeout_s} s:\n{self.logs()}")
                time.sleep(0.2)
            line = ready.read_text().strip()
            self.ready = dict(kv.split("=", 1) for kv in line.split()[1:] if "=" in kv)
            self.instance = int(self.ready["instance"])
            self.boot_s = float(self.ready.get("boot_s", "nan"))
        except BaseException:
            self.stop(check=False)
            raise
        return self

    def logs(self, lines: int = 40) -> str:
        out = []
        for name in ("run.log", "work/px4.log", "work/agent.log"):
            p = (self.tmp / name) if self.tmp else None
            if p and p.exists():
                tail = p.read_text(errors="replace").splitlines()[-lines:]
                out.append(f"--- {name} (last {len(tail)} lines)\n" + "\n".join(tail))
        return "\n".join(out)

    def stop(self, check: bool = True) -> int | None:
        """SIGTERM run.sh (it shuts PX4 down and stops the agent), wait, remove everything.
        With `check`, a non-zero exit raises (with the logs)."""
        rc = None
        err = None
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGTERM)
            try:
                rc = self.proc.wait(40)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                rc = self.proc.wait(10)
                err = "run.sh did not stop within 40 s of SIGTERM (killed)"
            # a SIGKILLed run.sh leaves PX4 and the agent: stop them by their pids
            for key in ("px4_pid", "agent_pid"):
                pid = self.ready.get(key, "")
                if pid.isdigit() and _alive(int(pid)):
                    os.kill(int(pid), signal.SIGKILL)
                    err = err or f"{key} {pid} was still running after run.sh stopped"
            if err is None and rc != 0:
                err = f"run.sh exit status {rc} at stop"
            self._log.close()
            self.proc = None
        if err and check:
            err += "\n" + self.logs()
        if self.instance is not None:
            _remove_stale_instance_files(self.instance)
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None
        atexit.unregister(self.stop)
        if err and check:
            raise Px4KitError(err)
        return rc

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    # -- PX4 client commands (uORB, parameters, commander)

    def cmd(self, name: str, *args: str, timeout: float = 15.0, check: bool = True) -> str:
        """Run bin/px4-<name> --instance N ARGS; its stdout (raises on failure with `check`)."""
        exe = self.bin / f"px4-{name}"
        r = subprocess.run([str(exe), "--instance", str(self.instance), *args], capture_output=True, text=True,
                           timeout=timeout)
        if check and r.returncode != 0:
            raise Px4KitError(f"px4-{name} {' '.join(args)}: exit {r.returncode}\n{r.stdout}\n{r.stderr}")
        return r.stdout

    def listener(self, topic: str, n: int = 1, instance: int | None = None) -> list[dict]:
        """n samples of a uORB topic through px4-listener, as dicts (empty if none)."""
        args = [topic, "-n", str(n)]
        if instance is not None:
            args += ["-i", str(instance)]
        out = self.cmd("listener", *args, check=False)
        return parse_listener(out)

    def listen1(self, topic: str) -> dict | None:
        s = self.listener(topic, 1)
        return s[0] if s else None

    def param_show(self, name: str) -> str:
        out = self.cmd("param", "show", "-q", name).strip().splitlines()
        return out[-1].strip() if out else ""

    def param_set(self, name: str, value) -> None:
        self.cmd("param", "set", name, str(value))

    def commander(self, *args: str, timeout: float = 15.0) -> str:
        return self.cmd("commander", *args, timeout=timeout, check=False)

    # -- DDS (the kit's reader and its types)

    def dds_read(self, topics: list[str], secs: float = 3.0) -> dict[str, dict]:
        """The kit's tools/px4_dds_read.py --json: {topic: {"rate_hz":.., "last": {...}}}."""
        r = subprocess.run([sys.executable, str(self.dir / "tools" / "px4_dds_read.py"), "--secs", str(secs),
                            "--domain", str(self.domain_id), "--json", *topics],
                           capture_output=True, text=True, timeout=secs + 30)
        import json
        out = {}
        for line in r.stdout.splitlines():
            if line.startswith("{"):
                d = json.loads(line)
                out[d["topic"].split("/")[-1]] = d
        return out

    def idl_type(self, name: str):
        """Cyclone DDS type px4_msgs::msg::dds_::<name>_ built from the kit's msg/<name>.msg."""
        tools = str(self.dir / "tools")
        if tools not in sys.path:
            sys.path.insert(0, tools)
        import px4_dds_read  # noqa: E402  (the kit's module)
        return px4_dds_read.idl_type(name)


def _remove_stale_instance_files(instance: int) -> None:
    """Remove /tmp/px4_lock-N and /tmp/px4-sock-N unless a PX4 server holds the lock.

    The PX4 server holds a POSIX write lock (lockf) on its lock file while it runs; every
    client command (px4-param ...) creates the lock file if it is missing, so
    asking a client whether the instance is in use would itself leave one.
    """
    import fcntl
    lock = Path(f"/tmp/px4_lock-{instance}")
    sock = Path(f"/tmp/px4-sock-{instance}")
    try:
        fd = os.open(lock, os.O_RDONLY)
    except FileNotFoundError:
        sock.unlink(missing_ok=True)  # no lock file: no server can hold it
        return
    try:
        fcntl.lockf(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return  # a running PX4 (another test's) owns the instance now
    try:
        lock.unlink(missing_ok=True)
        sock.unlink(missing_ok=True)
    finally:
        os.close(fd)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return True
    except OSError:
        return False

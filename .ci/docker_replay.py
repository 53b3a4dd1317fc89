"""Replay the Dockerfile's install steps in a fresh virtual environment, then smoke-test.

No Docker engine runs on the project's machines, and base images cannot be pulled (only the
package registries are reachable), so the image's install steps are proven this way: the
``ENV`` lines and the ``RUN`` steps between ``# replay-begin`` and ``# replay-end`` run in a
new venv against a copy of what the ``COPY`` lines copy (the install is from the hash-checked
lock, requirements/docker.lock); then the installed ``scalejam serve`` starts as the image's
CMD would (0.0.0.0 replaced by 127.0.0.1, the port by a free one), its health check must
answer, a viewer without the token must be refused and one with it served. Last, a CMD that
leaves out ``--require-token`` (as ``docker run IMAGE serve ...`` would) must still refuse a
viewer without a token.

    python .ci/docker_replay.py        # exit 0 when the replay and the smoke test pass
"""

from __future__ import annotations

import http.client
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def parse(dockerfile: Path) -> tuple[dict[str, str], list[str], list[str], list[str]]:
    text = dockerfile.read_text().replace("\\\n", " ")
    env: dict[str, str] = {}
    copies: list[str] = []
    runs: list[str] = []
    cmd: list[str] = []
    replay = False
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith("# replay-begin"):
            replay = True
        elif line.startswith("# replay-end"):
            replay = False
        elif line.startswith("ENV "):
            for k, v in re.findall(r"(\w+)=(\S+)", line[4:]):
                env[k] = v
        elif line.startswith("COPY "):
            copies += line.split()[1:-1]
        elif line.startswith("RUN ") and replay:
            runs.append(line[4:])
        elif line.startswith("CMD "):
            cmd = [a.strip().strip('"') for a in line[4:].strip("[] ").split(",")]
    return env, copies, runs, cmd


def smoke(venv_bin: Path, args: list[str], env: dict[str, str], cwd: Path,
          token: str | None) -> None:
    """Serve as the image would; the health check answers, viewers need the token."""
    proc = subprocess.Popen([str(venv_bin / "scalejam"), *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        url = ""
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not url:
            line = proc.stdout.readline() if proc.stdout else ""
            if line.startswith("scalejam explorer: "):
                url = line.split()[2]
            elif not line and proc.poll() is not None:
                break
        m = re.fullmatch(r"http://[^/]+:(\d+)/t/([A-Za-z0-9._~-]+)/", url)
        assert m, f"serve printed no URL with a token: {url!r} (args {args})"
        assert token is None or m[2] == token, url
        port = int(m[1])

        def get(path: str) -> int:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            try:
                c.request("GET", path)
                return c.getresponse().status
            finally:
                c.close()

        assert get("/healthz") == 200, "health check failed"
        assert get("/") == 403, f"a viewer without the token was served (args {args})"
        assert get(f"/t/{m[2]}/") == 200, "a viewer with the token was refused"
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def main() -> int:
    env, copies, runs, cmd = parse(ROOT / "Dockerfile")
    assert runs, "no RUN steps between the replay markers"
    with tempfile.TemporaryDirectory(prefix="scalejam-docker-replay-") as tmp:
        tmpd = Path(tmp)
        src = tmpd / "src"
        src.mkdir()
        for item in copies:
            p = ROOT / item
            (src / item).parent.mkdir(parents=True, exist_ok=True)
            (shutil.copytree if p.is_dir() else shutil.copy2)(p, src / item)
        subprocess.run([sys.executable, "-m", "venv", str(tmpd / "venv")], check=True)
        venv_bin = tmpd / "venv" / "bin"
        run_env = dict(os.environ, **{k: v.replace("/opt/scalejam", str(tmpd)) for k, v in
                                      env.items()})
        run_env["PATH"] = f"{venv_bin}{os.pathsep}{run_env['PATH']}"
        run_env.pop("PYTHONPATH", None)
        for step in runs:
            print(f"replay: RUN {step}", flush=True)
            subprocess.run(["bash", "-c", f"set -euo pipefail; {step}"], cwd=src, env=run_env,
                           check=True)
        assert cmd[:1] == ["serve"], cmd
        args = [a if a != "0.0.0.0" else "127.0.0.1" for a in cmd]
        args[args.index("--port") + 1] = "0"
        token = "replay-token"
        smoke(venv_bin, args, dict(run_env, SCALEJAM_TOKEN=token), tmpd, token)
        # `docker run IMAGE serve --host 0.0.0.0 --port 8080` (no --require-token, no token):
        # the image's SCALEJAM_REQUIRE_TOKEN still makes one up and refuses viewers without it
        bare = [a for a in args if a != "--require-token"]
        smoke(venv_bin, bare, {k: v for k, v in run_env.items() if k != "SCALEJAM_TOKEN"}, tmpd,
              None)
    print("docker replay: install steps and smoke test passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())

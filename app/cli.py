"""The ``scalejam`` command: the core's commands plus ``serve``, which starts the explorer.

viser is imported only when ``serve`` runs, so the model commands stay light.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import stat
import sys
import time
from collections.abc import Sequence
from typing import Any

from scalejam_core.cli import CliError, Command, LazyCommand
from scalejam_core.cli import main as core_main
from scalejam_core.presets import PRESET_NAMES
from scalejam_core.warmup import announce_and_compile

from . import require_explorer
from .limits import DEFAULT_MAX_SAMPLES, DEFAULT_MAX_SESSIONS

__all__ = ["main"]

FAST_RENDER_ENV = "SCALEJAM_FAST_RENDER"
TOKEN_ENV = "SCALEJAM_TOKEN"
REQUIRE_TOKEN_ENV = "SCALEJAM_REQUIRE_TOKEN"  # the Docker image sets it: a CMD cannot drop it
GIL_SWITCH_INTERVAL = 0.001  # [s]; see _serve
MAX_TOKEN_FILE_BYTES = 4096


def _add_serve(sub: Any) -> None:
    p = sub.add_parser(
        "serve",
        description="Start the explorer: a web page with the scaled spring in 3D, jammed and "
                    "unjammed side by side, sliders for every parameter and the hysteresis "
                    "plots. Open the printed URL in a browser.",
        epilog="examples:\n  scalejam serve\n  scalejam serve --port 0 --preset bending-bent\n"
               "  scalejam serve --host 0.0.0.0 --shared    # a design review on the lab LAN",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080,
                   help="port (default 8080; 0 picks a free one; a busy port moves to the next)")
    p.add_argument("--preset", choices=PRESET_NAMES, default="tension", metavar="PRESET",
                   help=f"what to open with: {', '.join(PRESET_NAMES)} (default: tension)")
    p.add_argument("--shared", action="store_true",
                   help="presenter mode: every viewer sees and drives one shared state")
    p.add_argument("--token-file", metavar="PATH",
                   help="require the token in this file from every viewer (the printed URL "
                        f"carries it; or set {TOKEN_ENV})")
    p.add_argument("--token", default=None,
                   help="the token itself: visible to every local user in `ps`, prefer "
                        "--token-file")
    p.add_argument("--require-token", action="store_true",
                   help="refuse viewers without a token; make one up if none is given (also "
                        f"{REQUIRE_TOKEN_ENV}=1)")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="also accept websockets from pages at ORIGIN (repeatable; "
                        "default: only the explorer's own page)")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="also serve requests whose Host is NAME (repeatable; default: the "
                        "bound address and localhost, and any IP address when bound to "
                        "0.0.0.0); other names are refused (DNS rebinding)")
    p.add_argument("--max-sessions", type=int, default=DEFAULT_MAX_SESSIONS, metavar="N",
                   help="most browser tabs connected at once; the next one gets a page saying "
                        f"the explorer is full (default {DEFAULT_MAX_SESSIONS})")
    p.add_argument("--max-samples", type=int, default=DEFAULT_MAX_SAMPLES, metavar="N",
                   help="most samples (cycles x steps per cycle) one run may hold; larger "
                        f"states are refused (default {DEFAULT_MAX_SAMPLES:,})")
    p.add_argument("--allow-share", action="store_true",
                   help="let a viewer open viser's public share tunnel (off by default)")
    p.add_argument("--fast-render", action="store_true",
                   default=os.environ.get(FAST_RENDER_ENV, "") not in ("", "0"),
                   help=f"no environment map or shadows (software GL, tests; or set "
                        f"{FAST_RENDER_ENV}=1)")


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _check_token(source: str, token: str) -> str:
    from .security.http import check_token  # noqa: PLC0415  (imports viser)

    try:
        return check_token(token)
    except ValueError as e:
        raise CliError(f"{source}: {e}") from None


def _read_token_file(path: str) -> str:
    try:
        with open(path, "rb") as fh:
            mode = os.fstat(fh.fileno()).st_mode
            if not stat.S_ISREG(mode):
                raise CliError(f"--token-file {path}: not a regular file")
            raw = fh.read(MAX_TOKEN_FILE_BYTES + 1)
    except OSError as e:
        raise CliError(f"--token-file {path}: {e.strerror or e}") from None
    if len(raw) > MAX_TOKEN_FILE_BYTES:
        raise CliError(f"--token-file {path}: more than {MAX_TOKEN_FILE_BYTES} bytes; it should "
                       "hold the token alone")
    try:
        text = raw.decode("ascii").strip()
    except UnicodeDecodeError:
        raise CliError(f"--token-file {path}: the token may hold only A-Z a-z 0-9 - . _ ~ "
                       "(the file has non-ASCII bytes)") from None
    if not text:
        raise CliError(f"--token-file {path}: the file is empty")
    if mode & (stat.S_IRGRP | stat.S_IROTH):
        print(f"scalejam: WARNING: --token-file {path} is readable by other users "
              f"(chmod 600 {path})", file=sys.stderr)
    return _check_token(f"--token-file {path}", text)


def _token(args: argparse.Namespace) -> str | None:
    """The token from --token-file, --token or SCALEJAM_TOKEN (one of them), or None."""
    if args.token_file is not None and args.token is not None:
        raise CliError("give --token-file or --token, not both")
    if args.token_file is not None:
        return _read_token_file(args.token_file)
    if args.token is not None:
        token = _check_token("--token", args.token)
        print("scalejam: WARNING: --token on the command line is visible to every user of this "
              f"machine (ps, /proc); use --token-file PATH or {TOKEN_ENV}", file=sys.stderr)
        return token
    env = os.environ.get(TOKEN_ENV)
    if env is None:
        return None
    if not env:
        raise CliError(f"{TOKEN_ENV} is set but empty; unset it to serve without a token, or "
                       "give one")
    return _check_token(TOKEN_ENV, env)


def _require_token(args: argparse.Namespace) -> bool:
    env = os.environ.get(REQUIRE_TOKEN_ENV, "")
    if env not in ("", "0", "1"):
        raise CliError(f"{REQUIRE_TOKEN_ENV}={env!r}: must be 0 or 1")
    return args.require_token or env == "1"


def _serve(args: argparse.Namespace) -> int:
    require_explorer("scalejam serve")
    if not 0 <= args.port <= 65535:
        raise CliError(f"--port {args.port}: must be in [0, 65535]")
    if args.max_sessions < 1:
        raise CliError(f"--max-sessions {args.max_sessions}: must be at least 1")
    if args.max_samples < 2:
        raise CliError(f"--max-samples {args.max_samples}: must be at least 2")
    token = _token(args)
    from .security.http import split_host  # noqa: PLC0415  (viser only here)
    from .server import Explorer, limit_malloc_arenas  # noqa: PLC0415

    for name in args.allow_host:
        parsed = split_host(name)
        if parsed is None or parsed[1] is not None or "*" in name:
            raise CliError(f"--allow-host {name!r}: give a host name or address, without "
                           "scheme, port or wildcard")
    limit_malloc_arenas()
    # Many threads hand work to each other here (viser's event loop and pool, one model runner
    # per session); a shorter GIL switch interval than the 5 ms default cuts each hand-off's wait.
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    if _require_token(args) and not token:
        token = Explorer.new_token()
    announce_and_compile(sys.stderr)  # on a cold cache the first page would wait in silence
    try:
        explorer = Explorer(host=args.host, port=args.port, preset=args.preset,
                            shared=args.shared, fast_render=args.fast_render, token=token,
                            allowed_origins=tuple(args.allow_origin),
                            allow_share=args.allow_share,
                            allowed_hosts=tuple(args.allow_host),
                            max_sessions=args.max_sessions, max_samples=args.max_samples)
    except OSError as e:
        raise CliError(f"--host {args.host}: cannot serve there ({e.strerror or e})") from None
    except ValueError as e:
        raise CliError(str(e)) from None
    if args.port not in (0, explorer.port):
        print(f"scalejam: port {args.port} is in use; serving on {explorer.port} instead",
              file=sys.stderr)
    if not _is_loopback(args.host) and not token:
        print(f"scalejam: WARNING: serving on {args.host} without a token: anyone who can "
              "reach this machine on that network can connect and change the model "
              f"(use --token-file or {TOKEN_ENV})", file=sys.stderr)
    elif not _is_loopback(args.host):
        print(f"scalejam: serving on {args.host}; viewers need the token in the URL",
              file=sys.stderr)
    mode = "shared (presenter) mode" if args.shared else "one session per browser tab"
    print(f"scalejam explorer: {explorer.url}  ({mode}; Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("scalejam: stopping", file=sys.stderr)
    finally:
        explorer.stop()
    return 0


COMMANDS: dict[str, Command] = {"serve": (_add_serve, _serve)}
# the app's commands for the core's command line (each module imported when chosen; named from
# this module's own name, so they follow the package wherever it is installed)
APP_COMMANDS: dict[str, LazyCommand] = {
    "serve": (__name__, "start the 3D explorer in the browser"),
    "report": (f"{__package__}.report_cli",
               "write a one-file design review (HTML, opens offline)"),
}


def main(argv: Sequence[str] | None = None) -> int:
    return core_main(argv, extra=APP_COMMANDS)


if __name__ == "__main__":
    sys.exit(main())

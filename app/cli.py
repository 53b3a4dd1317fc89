"""The ``scalejam`` command: the core's commands plus ``serve``, which starts the explorer.

viser is imported only when ``serve`` runs, so the model commands stay light.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

from scalejam_core.cli import CliError
from scalejam_core.cli import main as core_main
from scalejam_core.presets import PRESET_NAMES

from .report_cli import COMMANDS as REPORT_COMMANDS

__all__ = ["main"]

FAST_RENDER_ENV = "SCALEJAM_FAST_RENDER"
TOKEN_ENV = "SCALEJAM_TOKEN"
GIL_SWITCH_INTERVAL = 0.001  # [s]; see _serve


def _add_serve(sub: Any) -> None:
    p = sub.add_parser(
        "serve", help="start the 3D explorer in the browser",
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
    p.add_argument("--token", default=os.environ.get(TOKEN_ENV) or None,
                   help=f"require this token from every viewer (or set {TOKEN_ENV}); the "
                        "printed URL carries it")
    p.add_argument("--require-token", action="store_true",
                   help="refuse viewers without a token; make one up if none is given")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="also accept websockets from pages at ORIGIN (repeatable; "
                        "default: only the explorer's own page)")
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


def _serve(args: argparse.Namespace, *, block: bool = True) -> Any:
    if not 0 <= args.port <= 65535:
        raise CliError(f"--port {args.port}: must be in [0, 65535]")
    from .server import Explorer, limit_malloc_arenas  # noqa: PLC0415  (viser only here)

    limit_malloc_arenas()
    # Many threads hand work to each other here (viser's event loop and pool, one model runner
    # per session); a shorter GIL switch interval than the 5 ms default cuts each hand-off's wait.
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    token = args.token
    if args.require_token and not token:
        token = Explorer.new_token()
    try:
        explorer = Explorer(host=args.host, port=args.port, preset=args.preset,
                            shared=args.shared, fast_render=args.fast_render, token=token,
                            allowed_origins=tuple(args.allow_origin),
                            allow_share=args.allow_share)
    except OSError as e:
        raise CliError(f"--host {args.host}: cannot serve there ({e.strerror or e})") from None
    if args.port not in (0, explorer.port):
        print(f"scalejam: port {args.port} is in use; serving on {explorer.port} instead",
              file=sys.stderr)
    if not _is_loopback(args.host) and not token:
        print(f"scalejam: WARNING: serving on {args.host} without a token: anyone who can "
              "reach this machine on that network can connect and change the model "
              f"(use --token or {TOKEN_ENV})", file=sys.stderr)
    elif not _is_loopback(args.host):
        print(f"scalejam: serving on {args.host}; viewers need the token in the URL",
              file=sys.stderr)
    mode = "shared (presenter) mode" if args.shared else "one session per browser tab"
    print(f"scalejam explorer: {explorer.url}  ({mode}; Ctrl-C to stop)", flush=True)
    if not block:
        return explorer
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("scalejam: stopping", file=sys.stderr)
    finally:
        explorer.stop()
    return 0


COMMANDS = {"serve": (_add_serve, _serve), **REPORT_COMMANDS}


def main(argv: Sequence[str] | None = None) -> int:
    return core_main(argv, extra=COMMANDS)


if __name__ == "__main__":
    sys.exit(main())

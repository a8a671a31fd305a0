"""`husp serve` (the trainee's app server) and `husp demo` (server + virtual probe + the
bundled cases, built on first run)."""

import argparse
import logging
import socket
import sys
from pathlib import Path

from husp import REPO_ROOT
from husp.server.source_spec import SOURCE_HELP, check_startup_spec, make_source_factory

DEFAULT_PORT = 8770
DEFAULT_CASES = REPO_ROOT / "cache" / "cases"
DEFAULT_AUTHORED = REPO_ROOT / "authored"  # `husp author`'s library (kept apart from the cache)


def port_free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def run_server(
    *,
    host: str,
    port: int,
    probe: str,
    cases: Path,
    web_dir: Path,
    recordings: Path,
    rate_hz: float,
    motion: str | None,
    banner: str = "",
    loopback_only: bool = True,
    authoring: bool = False,
    db: Path | None = None,
    course: Path | None = None,
) -> int:
    from aiohttp import web

    from husp.server.app import Hub, make_app
    from husp.server.library import CaseLibrary

    library = CaseLibrary(cases)
    factory = make_source_factory(recordings, rate_hz, motion)
    try:  # a bad recording fails here, not later in the page
        check_startup_spec(probe)
    except (ValueError, OSError) as e:
        print(f"husp serve: --probe {probe}: {e}", file=sys.stderr)
        return 2
    if course is not None:  # a bad course file is refused before anything starts
        from husp.assess.course import CourseError, load_course

        try:
            followed = load_course(course)
        except CourseError as e:
            print(f"husp serve: --course: {e}", file=sys.stderr)
            return 2
    # Bind before anything starts (a virtual probe's huspd among them): a port in use is
    # a clear message and an exit, with nothing left behind.
    try:
        sock = listen_socket(host, port)
    except OSError as e:
        print(f"husp serve: cannot listen on {host}:{port}: {e.strerror or e}", file=sys.stderr)
        return 2
    hub = Hub(library, factory, probe, recordings)
    if db is not None:
        hub.history_path = db
    if course is not None:
        hub.course = followed
    studio = None
    if authoring:
        from husp.server.author import Studio

        cases.mkdir(parents=True, exist_ok=True)
        studio = Studio(cases)
    app = make_app(hub, web_dir, loopback_only=loopback_only, studio=studio)
    if not (web_dir / "index.html").is_file():
        print(f"husp serve: warning: {web_dir}/index.html missing: run `make web`", file=sys.stderr)
    url = f"http://{host}:{port}/"
    n = len(library.ids())
    print(f"HUSP server: {n} case{'s' if n != 1 else ''} from {cases}; probe: {probe}")
    for name, message in sorted(library.errors.items()):  # listed in the page as unusable
        print(f"  unusable case {name}: {message}", file=sys.stderr)
    print(banner or f"Open {url} in your browser.", flush=True)
    # SIGTERM and SIGINT both end run_app; its clean-up closes the pages' WebSockets
    # (going away), stops the pose source and its child processes.
    with sock:
        web.run_app(app, sock=sock, print=None, handle_signals=True, shutdown_timeout=2.0)
    return 0


def listen_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on (host, port); OSError if the port is taken."""
    family, kind, proto, _, addr = socket.getaddrinfo(
        host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
    )[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(addr)
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    sock.set_inheritable(False)
    return sock


def _serve(args: argparse.Namespace) -> int:
    _logging(args.verbose)
    if args.host not in ("127.0.0.1", "localhost", "::1") and not args.i_know:
        print(
            "husp serve: refusing to listen beyond this machine without --allow-remote",
            file=sys.stderr,
        )
        return 2
    return run_server(
        host=args.host,
        port=args.port,
        probe=args.probe,
        cases=Path(args.cases),
        web_dir=Path(args.web),
        recordings=Path(args.recordings),
        rate_hz=args.rate,
        motion=args.motion,
        loopback_only=not args.i_know,
        db=Path(args.db) if args.db else None,
        course=Path(args.course) if args.course else None,
    )


def _author(args: argparse.Namespace) -> int:
    _logging(args.verbose)
    port = args.port
    url = f"http://127.0.0.1:{port}/author.html"
    banner = (
        f"\n  HUSP authoring studio: cases are saved into {args.cases}\n"
        f"  Open  {url}  in your browser.\n  (Ctrl+C stops it.)\n"
    )
    return run_server(
        host="127.0.0.1",
        port=port,
        probe=args.probe,
        cases=Path(args.cases),
        web_dir=Path(args.web),
        recordings=Path(args.recordings),
        rate_hz=args.rate,
        motion=args.motion,
        banner=banner,
        authoring=True,
    )


def _demo(args: argparse.Namespace) -> int:
    _logging(args.verbose)
    cases = Path(args.cases)
    if not any(cases.glob("*/case.json")):
        print(f"First run: building the bundled cases into {cases} (a minute or two)…", flush=True)
    try:
        from husp.phantom.build import ensure_bundled

        ensure_bundled(cases, progress=True)  # cached: only a hash check when nothing changed
    except Exception as e:  # a failed build must say why, and stop
        print(f"husp demo: building the bundled cases failed: {e}", file=sys.stderr)
        return 1
    web_dir = Path(args.web)
    if not (web_dir / "index.html").is_file():
        print(
            "husp demo: the web app is not built; run `make demo` (or `make web`)", file=sys.stderr
        )
        return 1
    port = args.port
    while not port_free("127.0.0.1", port) and port < args.port + 20:
        port += 1
    url = f"http://127.0.0.1:{port}/"
    banner = (
        f"\n  HUSP demo running with the virtual probe.\n"
        f"  Open  {url}  in your browser.\n"
        f"  (Ctrl+C stops it; `husp serve --help` for real probes and recordings.)\n"
    )
    return run_server(
        host="127.0.0.1",
        port=port,
        probe=args.probe,
        cases=cases,
        web_dir=web_dir,
        recordings=Path(args.recordings),
        rate_hz=args.rate,
        motion=args.motion,
        banner=banner,
        db=Path(args.db) if args.db else None,
    )


def _logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
    )
    logging.getLogger("aiohttp.access").setLevel(logging.WARNING)


def _common(p: argparse.ArgumentParser, probe_default: str) -> None:
    p.add_argument("--probe", default=probe_default, help=SOURCE_HELP + " (default: %(default)s)")
    p.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help="HTTP port (default: %(default)s)"
    )
    p.add_argument(
        "--cases", default=str(DEFAULT_CASES), help="case library folder (default: %(default)s)"
    )
    p.add_argument(
        "--web",
        default=str(REPO_ROOT / "web" / "dist"),
        help="built web app (default: %(default)s)",
    )
    p.add_argument(
        "--recordings",
        default=str(REPO_ROOT / "out" / "recordings"),
        help="where the Rec button writes sessions (default: %(default)s)",
    )
    p.add_argument(
        "--rate", type=float, default=30.0, help="virtual probe rate, Hz (default: %(default)s)"
    )
    p.add_argument(
        "--motion",
        default=None,
        help="virtual probe: a motion-stream CSV to play (default: live motion, from the "
        "orientation the page's keys and drag ask for)",
    )
    p.add_argument(
        "--db",
        default=None,
        help="the trainees' history (default: $XDG_DATA_HOME/husp/history.sqlite)",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="serve the trainee's app (HTTP + WebSocket) on this machine",
        description="Serve the HUSP training app: the web UI, the case library and a "
        "WebSocket carrying the live pose, images, contours and target state. Binds "
        "127.0.0.1; pages from other origins are refused.",
    )
    _common(p, "auto")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: %(default)s)")
    p.add_argument(
        "--allow-remote",
        dest="i_know",
        action="store_true",
        help="allow --host other than loopback, and Host names other than loopback ones "
        "(the app has no authentication: only on a network you trust)",
    )
    p.add_argument(
        "--course",
        default=None,
        metavar="FILE",
        help="a course file (TOML, docs/assessment.md §7): the exercise panel follows its "
        "steps, each unlocked once the one before it is mastered",
    )
    p.set_defaults(func=_serve)

    a = sub.add_parser(
        "author",
        help="the authoring studio: the app with its Author mode on a case library folder",
        description="Serve the HUSP app with its Author mode (docs/authoring.md): import a "
        "recording or open a case, set targets with the probe, draw structures, write the "
        "teaching text, save into the library folder (--cases; versions kept), export.",
    )
    _common(a, "virtual")
    a.set_defaults(func=_author, cases=str(DEFAULT_AUTHORED))

    d = sub.add_parser(
        "demo",
        help="the demo: app server + virtual probe + bundled cases (built on first run)",
        description="Start the HUSP app with the virtual probe and the bundled cases "
        "(built on first run with `husp cases build`), and print the address to open.",
    )
    _common(d, "virtual")
    d.set_defaults(func=_demo)

"""``lightsq view RUN_DIR`` / ``lightsq-view RUN_DIR``: serve the viewer until Ctrl-C."""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from lightsq.errors import LightSQError
from lightsq.viewer.server import make_server, url


class _Parser(argparse.ArgumentParser):
    """argparse with errors in one line, like the rest of lightsq."""

    def error(self, message):
        print(f"lightsq view: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{port} is not a port number (0-65535)")
    return port


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="lightsq view",
        description="Show a lightsq run folder in the browser (served on 127.0.0.1 only); "
                    "select a primitive and refine it with the multiscale stage, or edit "
                    "primitives and save them as a new run.")
    p.add_argument("run_dir", help="a run folder written by lightsq (has primitives.json)")
    p.add_argument("--port", type=_port, default=0, help="port on 127.0.0.1 (default: a free one)")
    p.add_argument("--verbose", action="store_true", help="log every request")
    return p


def _stop(signum, frame):  # Ctrl-C and SIGTERM both end the server cleanly
    raise KeyboardInterrupt


def main(argv=None) -> int:
    """Console entry point; returns the exit status."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    try:
        server, viewer = make_server(args.run_dir, port=args.port)
    except LightSQError as err:
        print(f"lightsq view: error: {err}", file=sys.stderr)
        return 1
    except OSError as err:
        print(f"lightsq view: error: cannot listen on 127.0.0.1:{args.port} ({err.strerror or err})",
              file=sys.stderr)
        return 1
    # Explicitly, so Ctrl-C works even where the shell started us with SIGINT ignored.
    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    print(f"lightsq view: {viewer.runs[0].path} at {url(server)}  (Ctrl-C to stop)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        abandoned = viewer.abandon()
        if abandoned is not None:
            print(f"lightsq view: a refine or edit was cut short; removed its unfinished folder {abandoned}",
                  file=sys.stderr)
    print("lightsq view: stopped", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

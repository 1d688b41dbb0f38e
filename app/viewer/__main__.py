"""Serve stored result files in the viewer: ``python -m app.viewer RESULT.json|DIR ...``."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from app.viewer.file_source import FileSource
from app.viewer.server import Viewer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("paths", nargs="+", type=Path, help="result JSON files or directories")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8080)
    args = parser.parse_args()
    viewer = Viewer(host=args.host, port=args.port, source=FileSource(args.paths))
    viewer.start()
    print(f"viewer at {viewer.url}/?run=<file stem>", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        viewer.stop()


if __name__ == "__main__":
    main()

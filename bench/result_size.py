"""What one stored run costs on disk, per strategy, and what other encodings would give.

The service stores each result as its JSON (series rounded to 7 decimals) compressed with gzip
level 1 (``RESULT_GZIP_LEVEL``), and serves those bytes as they are to clients that accept gzip. Printed side by side for
one run of each strategy: samples, raw JSON, the stored size, gzip 9, xz (stdlib lzma, which the
API would have to re-encode for every download), and the series as float32 columns in a
compressed .npz (binary, but noisier digits compress worse than rounded text). Then the time to
store it (pydantic-core's encoder, then gzip), and the standard library's ``json.dumps`` of the same
JSON beside it.

Usage: .venv/bin/python bench/result_size.py
"""

from __future__ import annotations

import gzip
import io
import json
import lzma
import time

import numpy as np

from app.executors.execution import encode_result, finite
from sim.config import ControlConfig, RunConfig
from sim.run import simulate

CONFIGS = {
    "push": RunConfig(strategy="push"),
    "avoid": RunConfig(strategy="avoid"),
    "force_feedback (eq7)": RunConfig(
        strategy="force_feedback", control=ControlConfig(tracker="eq7")
    ),
}


def timed(f):
    t0 = time.perf_counter()
    out = f()
    return out, 1e3 * (time.perf_counter() - t0)


def main() -> None:
    print(
        f"{'strategy':22s} {'samples':>7s} {'raw JSON':>9s} {'stored':>9s} {'gzip 9':>14s} "
        f"{'xz':>14s} {'float32 npz':>12s} {'store ms':>9s} {'json.dumps ms':>14s}"
    )
    for name, config in CONFIGS.items():
        result = simulate(config)
        data = result.to_json()
        encode_result(data)  # the first call pays for the serializer's set-up
        (stored, raw_size), stored_ms = timed(lambda d=data: encode_result(d))
        _, stdlib_ms = timed(
            lambda d=data: json.dumps(finite(d), allow_nan=False, separators=(",", ":")).encode()
        )
        raw = gzip.decompress(stored)
        best, best_ms = timed(lambda r=raw: gzip.compress(r, compresslevel=9, mtime=0))
        xz, xz_ms = timed(lambda r=raw: lzma.compress(r))
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: v.astype(np.float32) for k, v in result.series.items()})
        rest = gzip.compress(json.dumps({k: v for k, v in data.items() if k != "series"}).encode())
        print(
            f"{name:22s} {len(result.series['t_s']):7d} {raw_size / 1e3:7.1f}kB "
            f"{len(stored) / 1e3:7.1f}kB {len(best) / 1e3:6.1f}kB {best_ms:4.0f}ms "
            f"{len(xz) / 1e3:6.1f}kB {xz_ms:4.0f}ms {(len(buf.getvalue()) + len(rest)) / 1e3:10.1f}kB"
            f" {stored_ms:9.1f} {stdlib_ms:14.1f}"
        )


if __name__ == "__main__":
    main()

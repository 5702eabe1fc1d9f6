"""Load on the service: concurrent clients over real HTTP against ``cmrobot serve``.

Starts ``cmrobot serve --workers W`` on a free loopback port, warms every worker up, then
runs ``--clients`` concurrent clients (asyncio, one keep-alive HTTP/1.1 connection each,
a request sent as soon as the previous answer arrived) that send ``--requests`` requests
each to ``POST /v1/inertia`` at random workspace poses (seeded; host angles uniform in the
workspace, configurations A-D at random). Every answer must be 200 with finite Jx, Jz;
a sample is compared with the in-process API (bit for bit). Then ``POST /v1/modes`` is
timed from one client, and ``POST /v1/inertia/batch`` with ``--batch`` poses per request
(one client, requests one after the other; target >= 50 000 poses/s in one 10 000-pose
request, against the single-pose requests/s above as the baseline). Last, natural frequencies
at many poses: ``--modes-batch`` poses of configuration D in one ``POST /v1/modes/batch``
(median of three requests) against the first ``--modes`` of the same poses sent one by one
to ``POST /v1/modes`` (one client, the same n_modes), as poses/s each and their ratio; the
single answers must equal the batch's bit for bit.

Prints throughput [requests/s], p50 / p99 latency [ms], errors and, as the baseline
measured in the same run, the in-process cost of the same work
(``robot.solve(...); composite_inertia(...)``, and
``natural_frequencies``). Targets (2-core machine): 0 errors, p50 <= 5 ms, >= 400
requests/s; /v1/modes p50 <= 30 ms. Note that with closed-loop clients the mean latency is
``clients / throughput`` (Little's law): 20 clients at p50 <= 5 ms need ~4000 requests/s, so
the latency is also measured at light load (one client per worker, after the main run).

Run: ``python benchmarks/bench_service.py [--workers 2] [--clients 20] [--requests 500]``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

import numpy as np
import pydantic_core

import cmrobot
from cmrobot.dynamics import natural_frequencies
from cmrobot.inertia import composite_inertia


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, workers: int) -> subprocess.Popen:
    log = tempfile.TemporaryFile()  # the server's output (read only if it fails to start)
    # cwd outside the source tree: ``-m`` puts the cwd first on sys.path (the installed package is meant)
    proc = subprocess.Popen([sys.executable, "-m", "cmrobot", "serve", "--port", str(port), "--workers", str(workers)],
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=tempfile.gettempdir())
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            log.seek(0)
            raise RuntimeError(f"cmrobot serve exited: {log.read().decode()[-2000:]}")
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/v1/parameters", timeout=2):
                return proc
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("cmrobot serve did not answer within 60 s")


class Connection:
    """One keep-alive HTTP/1.1 connection (a minimal client, so that the client side costs
    little CPU on the machine that also runs the server)."""

    def __init__(self, port: int) -> None:
        self.port = port

    async def open(self) -> None:
        self.reader, self.writer = await asyncio.open_connection("127.0.0.1", self.port)

    async def post(self, path: str, body: bytes) -> tuple[int, bytes]:
        head = (f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                f"Content-Length: {len(body)}\r\n\r\n").encode()
        self.writer.write(head + body)
        header = await self.reader.readuntil(b"\r\n\r\n")
        lines = header.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1])
        length = next(int(line.split(":", 1)[1]) for line in lines if line.lower().startswith("content-length:"))
        return status, await self.reader.readexactly(length)

    def close(self) -> None:
        self.writer.close()


def random_bodies(rng, count: int, limits) -> list[dict]:
    lower, upper = limits
    configs = rng.choice(list(cmrobot.CONFIGURATIONS), size=count)
    host = rng.uniform(lower, upper, size=(count, 4))
    return [{"config": str(c), "theta_rad": h.tolist(), "host": True} for c, h in zip(configs, host)]


async def load(port: int, bodies: list[list[dict]], path: str = "/v1/inertia") -> tuple[list[float], list[str], list[dict]]:
    latencies, errors, answers = [], [], []

    async def client(mine: list[dict]) -> None:
        conn = Connection(port)
        await conn.open()
        try:
            for body in mine:
                data = json.dumps(body).encode()
                start = time.perf_counter()
                status, reply = await conn.post(path, data)
                latencies.append(time.perf_counter() - start)
                doc = json.loads(reply)
                if status != 200:
                    errors.append(f"{status}: {reply[:200]!r}")
                elif path != "/v1/inertia":
                    continue
                elif not (np.isfinite(doc["Jx_kgm2"]) and np.isfinite(doc["Jz_kgm2"])):
                    errors.append(f"{status}: {reply[:200]!r}")
                elif len(answers) < 200:
                    answers.append((body, doc))
        finally:
            conn.close()

    await asyncio.gather(*(client(mine) for mine in bodies))
    return latencies, errors, answers


def batch_body(rng, count: int, limits) -> dict:
    """One /v1/inertia/batch request of configuration D at ``count`` random host poses."""
    lower, upper = limits
    return {"config": "D", "host": True, "theta_rad": (lower + (upper - lower) * rng.random((count, 4))).tolist()}


async def batch_requests(port: int, body: dict, count: int) -> tuple[list[float], list[float]]:
    """Wall times [s] of ``count`` batch requests, one after the other: (sent, answered, parsed
    and checked; sent and answered). The client parses the 1.2 MB answers with pydantic-core
    (the server's own parser), not the standard library's json: 3-4x less CPU taken from the
    server on the same cores."""
    conn = Connection(port)
    await conn.open()
    data, out, answered = json.dumps(body).encode(), [], []
    try:
        for _ in range(count):
            start = time.perf_counter()
            status, reply = await conn.post("/v1/inertia/batch", data)
            answered.append(time.perf_counter() - start)
            doc = pydantic_core.from_json(reply)
            out.append(time.perf_counter() - start)
            if status != 200 or doc["errors"] or not np.all(np.isfinite(np.array(doc["Jx_kgm2"], float))):
                raise RuntimeError(f"batch answer {status}: {reply[:300]!r}")
    finally:
        conn.close()
    return out, answered


async def modes_batch_against_single(port: int, rng, count: int, singles: int, limits) -> dict:
    """Poses/s of ``count`` poses of D in one POST /v1/modes/batch (median of 3) and of the first
    ``singles`` of them sent one by one to POST /v1/modes; the answers compared bit for bit."""
    lower, upper = limits
    theta = (lower + (upper - lower) * rng.random((count, 4))).tolist()
    batch = {"config": "D", "host": True, "n_modes": 10, "theta_rad": theta}
    conn = Connection(port)
    await conn.open()
    try:
        single_s, single_docs = [], []
        for pose in theta[:singles]:
            start = time.perf_counter()
            status, reply = await conn.post("/v1/modes", json.dumps({**batch, "theta_rad": pose}).encode())
            single_s.append(time.perf_counter() - start)
            if status != 200:
                raise RuntimeError(f"/v1/modes: {status} {reply[:300]!r}")
            single_docs.append(json.loads(reply))
        batch_s, data = [], json.dumps(batch).encode()
        for _ in range(3):
            start = time.perf_counter()
            status, reply = await conn.post("/v1/modes/batch", data)
            doc = json.loads(reply)
            batch_s.append(time.perf_counter() - start)
            if status != 200 or doc["errors"]:
                raise RuntimeError(f"/v1/modes/batch: {status} {reply[:300]!r}")
    finally:
        conn.close()
    differ = sum(one["frequencies_hz"] != doc["frequencies_hz"][k] for k, one in enumerate(single_docs))
    single_per_s, batch_per_s = len(single_s) / sum(single_s), count / float(np.median(batch_s))
    return {"modes_batch_poses": count, "modes_batch_median_s": float(np.median(batch_s)),
            "modes_batch_poses_per_s": batch_per_s, "modes_single_poses_per_s": single_per_s,
            "modes_batch_ratio": batch_per_s / single_per_s, "modes_batch_compared": len(single_docs),
            "modes_batch_mismatches": int(differ)}


async def sequential(port: int, path: str, bodies: list[dict]) -> list[float]:
    conn = Connection(port)
    await conn.open()
    out = []
    try:
        for body in bodies:
            start = time.perf_counter()
            status, reply = await conn.post(path, json.dumps(body).encode())
            out.append(time.perf_counter() - start)
            if status != 200:
                raise RuntimeError(f"{path}: {status} {reply[:300]!r}")
    finally:
        conn.close()
    return out


def in_process(bodies: list[dict]) -> tuple[float, dict]:
    robots = {c: cmrobot.load(c) for c in cmrobot.CONFIGURATIONS}
    start = time.perf_counter()
    out = {}
    for k, body in enumerate(bodies):
        robot = robots[body["config"]]
        pose = robot.solve(body["theta_rad"], host=True)
        out[k] = composite_inertia(robot, pose)
    return (time.perf_counter() - start) / len(bodies), robots


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2, help="uvicorn worker processes (default 2)")
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--requests", type=int, default=500, help="requests per client")
    parser.add_argument("--modes", type=int, default=40, help="/v1/modes requests (one client)")
    parser.add_argument("--batch", type=int, default=10_000, help="poses of each /v1/inertia/batch request (default 10 000)")
    parser.add_argument("--modes-batch", type=int, default=200,
                        help="poses of each /v1/modes/batch request (default 200; at most the server's MAX_MODES_BATCH_POSES, 250)")
    parser.add_argument("--seed", type=int, default=9)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    probe = cmrobot.load("A").workspace
    limits = (probe.host_lower_rad, probe.host_upper_rad)
    bodies = [random_bodies(rng, args.requests, limits) for _ in range(args.clients)]
    baseline_s, robots = in_process([b for mine in bodies for b in mine][:2000])

    port = free_port()
    proc = start_server(port, args.workers)
    try:
        warm = [random_bodies(rng, 50, limits) for _ in range(4 * args.workers)]
        asyncio.run(load(port, warm))  # every worker loads A-D and warms its threads
        start = time.perf_counter()
        latencies, errors, answers = asyncio.run(load(port, bodies))
        wall_s = time.perf_counter() - start
        light = [random_bodies(rng, args.requests, limits) for _ in range(args.workers)]
        light_latencies, light_errors, _ = asyncio.run(load(port, light))  # one client per worker
        errors += light_errors
        modes_bodies = random_bodies(rng, args.modes, limits)
        warm = [[body] for body in random_bodies(rng, 4 * args.workers, limits)]
        asyncio.run(load(port, warm, path="/v1/modes"))  # one connection each: every worker warms up
        modes_s = asyncio.run(sequential(port, "/v1/modes", modes_bodies))
        batch = batch_body(rng, args.batch, limits)
        batch_s, batch_answered_s = (times[2 * args.workers:] for times in  # the first warm every worker
                                     asyncio.run(batch_requests(port, batch, 2 * args.workers + 3)))
        modes_batch = asyncio.run(modes_batch_against_single(port, rng, args.modes_batch, args.modes, limits))
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

    mismatches = 0
    for body, doc in answers:  # the service's answer equals the in-process API's, bit for bit
        robot = robots[body["config"]]
        ref = composite_inertia(robot, robot.solve(body["theta_rad"], host=True))
        mismatches += (doc["Jx_kgm2"] != ref.Jx_kgm2) or (doc["Jz_kgm2"] != ref.Jz_kgm2)
    modes_robot = robots["D"]
    pose = modes_robot.solve(modes_bodies[0]["theta_rad"], host=True)
    natural_frequencies(modes_robot, pose)
    start = time.perf_counter()
    for body in modes_bodies[:10]:
        robot = robots[body["config"]]
        natural_frequencies(robot, robot.solve(body["theta_rad"], host=True))
    modes_baseline_s = (time.perf_counter() - start) / 10

    lat_ms = 1e3 * np.array(latencies)
    result = {
        "workers": args.workers, "clients": args.clients, "requests": len(latencies), "errors": len(errors),
        "throughput_per_s": len(latencies) / wall_s,
        "p50_ms": float(np.percentile(lat_ms, 50)), "p99_ms": float(np.percentile(lat_ms, 99)),
        "mean_ms": float(lat_ms.mean()),
        "light_clients": args.workers,
        "light_p50_ms": float(np.percentile(1e3 * np.array(light_latencies), 50)),
        "light_p99_ms": float(np.percentile(1e3 * np.array(light_latencies), 99)),
        "in_process_ms": 1e3 * baseline_s, "in_process_per_s": 1.0 / baseline_s,
        "compared_bit_for_bit": len(answers), "mismatches": int(mismatches),
        "modes_p50_ms": float(np.percentile(1e3 * np.array(modes_s), 50)),
        "modes_p99_ms": float(np.percentile(1e3 * np.array(modes_s), 99)),
        "modes_in_process_ms": 1e3 * modes_baseline_s,
        "batch_poses": args.batch,
        "batch_median_s": float(np.median(batch_s)),
        "batch_poses_per_s": args.batch / float(np.median(batch_s)),
        "batch_answered_median_s": float(np.median(batch_answered_s)),
        **modes_batch,
        "cpus": os.cpu_count(),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"/v1/inertia: {result['requests']} requests from {args.clients} clients to {args.workers} worker(s): "
              f"{result['errors']} errors, {result['throughput_per_s']:.0f} requests/s, p50 {result['p50_ms']:.2f} ms, "
              f"p99 {result['p99_ms']:.2f} ms (mean {result['mean_ms']:.2f} ms = clients / throughput)")
        print(f"  at light load ({result['light_clients']} client(s), one per worker): p50 {result['light_p50_ms']:.2f} ms, "
              f"p99 {result['light_p99_ms']:.2f} ms")
        print(f"  baseline in-process solve + composite_inertia: {result['in_process_ms']:.3f} ms "
              f"({result['in_process_per_s']:.0f} /s on one core); throughput ratio service / in-process "
              f"{result['throughput_per_s'] / result['in_process_per_s']:.2f}")
        print(f"  {result['compared_bit_for_bit']} answers compared with the in-process API: {result['mismatches']} differ")
        print(f"/v1/modes (one client): p50 {result['modes_p50_ms']:.1f} ms, p99 {result['modes_p99_ms']:.1f} ms; "
              f"in-process natural_frequencies {result['modes_in_process_ms']:.1f} ms")
        print(f"/v1/inertia/batch ({result['batch_poses']} poses per request, one client): median {result['batch_median_s']:.3f} s, "
              f"{result['batch_poses_per_s']:.0f} poses/s (answered, before the client parses: median "
              f"{result['batch_answered_median_s']:.3f} s; baseline, single /v1/inertia above: "
              f"{result['throughput_per_s']:.0f} requests/s; target >= 50 000 poses/s)")
        print(f"/v1/modes/batch ({result['modes_batch_poses']} poses of D per request, one client): median "
              f"{result['modes_batch_median_s']:.2f} s, {result['modes_batch_poses_per_s']:.1f} poses/s; baseline the first "
              f"{result['modes_batch_compared']} of them one by one to /v1/modes: {result['modes_single_poses_per_s']:.1f} poses/s; "
              f"ratio {result['modes_batch_ratio']:.2f}; {result['modes_batch_mismatches']} single answers differ from the batch's")
        for e in errors[:5]:
            print("  error:", e)
    return 0 if not errors and not mismatches and not result["modes_batch_mismatches"] else 1


if __name__ == "__main__":
    sys.exit(main())

"""A client of ``cmrobot serve``: the inertia at a pose, then an inertia map as a job.

Start the server first (``cmrobot serve``), then run
``python examples/service_client.py [--url http://127.0.0.1:8000]``. Only the standard
library is used: any language that speaks HTTP and JSON does the same. SI units and
radians in the API.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import urllib.request


def call(url: str, path: str, body: dict | None = None) -> dict:
    """GET ``path`` (or POST ``body`` as JSON) and return the JSON answer."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url + path, data=data, headers={"content-type": "application/json"})
    with urllib.request.urlopen(request, timeout=60) as response:
        return json.loads(response.read())


def tour(url: str, config: str = "D", host_deg=(0.0, 10.0, 40.0, 0.0), points_per_axis: int = 51) -> dict:
    """Jx, Jz at the host pose ``host_deg`` [deg] and the statistics of a map of ``config``."""
    pose = {"config": config, "theta_rad": [math.radians(v) for v in host_deg], "host": True}
    inertia = call(url, "/v1/inertia", pose)
    job = call(url, "/v1/maps", {"config": config, "points_per_axis": points_per_axis})
    while (state := call(url, job["url"]))["state"] in ("queued", "running"):
        time.sleep(0.1)
    if state["state"] != "done":
        raise RuntimeError(f"map job {job['id']} {state['state']}: {state['message']}")
    return {"Jx_kgm2": inertia["Jx_kgm2"], "Jz_kgm2": inertia["Jz_kgm2"], "motor_angles_rad": inertia["theta_rad"],
            "map_stats": state["result"]["stats"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--url", default="http://127.0.0.1:8000", help="the server (default http://127.0.0.1:8000)")
    args = parser.parse_args(argv)
    numbers = tour(args.url)
    print(f"D at host (0, 10, 40, 0) deg: Jx = {numbers['Jx_kgm2']:.3f}, Jz = {numbers['Jz_kgm2']:.3f} kg m^2")
    for quantity, stats in numbers["map_stats"].items():
        print(f"  {quantity} over the workspace: mean {stats['mean']:.2f}, min {stats['min']:.2f}, max {stats['max']:.2f} kg m^2")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Wall time of one campaign run locally and on a Dask LocalCluster (docs/campaigns.md, "On a
cluster, through Dask"). Needs the `dask` extra: ``pip install './python[dask]'``.

    python python/benchmarks/campaign_dask.py [SPEC] [--repeat 3]

SPEC defaults to examples/campaigns/quick.json. Each configuration runs ``--repeat`` times into
a fresh folder; the medians are printed: the run's wall time (``seconds`` of the summary, the
cluster already up), the jobs' own time (the sum of the rows' ``seconds``), and the overhead per
job, (wall time x workers - jobs' time) / jobs. The cluster's start-up is timed apart.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
from distributed import Client, LocalCluster

import uuvlmi

REPO = Path(__file__).resolve().parents[2]


def job_seconds(out):
    return sum(sum(pq.read_table(f, columns=["seconds"]).column("seconds").to_pylist()) for f in sorted(Path(out).glob("part-*.parquet")))


def measure(label, run, repeat, workers):
    walls, busy, jobs = [], [], 0
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            summary = run(Path(tmp) / "out")
            assert summary["ran"] == summary["jobs"] and summary["failed"] == 0, summary
            walls.append(summary["seconds"])
            busy.append(job_seconds(Path(tmp) / "out"))
            jobs = summary["jobs"]
    wall, work = statistics.median(walls), statistics.median(busy)
    overhead = (wall * workers - work) / jobs
    print(f"{label:<28} {jobs:>5} jobs  wall {wall * 1e3:8.1f} ms  jobs' time {work * 1e3:8.1f} ms  "
          f"overhead/job {overhead * 1e3:6.2f} ms  (median of {repeat})")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("spec", nargs="?", default=str(REPO / "examples" / "campaigns" / "quick.json"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    for threads in (1, 2):
        measure(f"local, jobs={threads}", lambda out: uuvlmi.campaign(args.spec, out=out, jobs=threads), args.repeat, threads)
    for workers in (1, 2):
        started = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster, Client(cluster) as client:
            client.run(lambda: __import__("uuvlmi"))  # the workers import the package once, as a first batch would
            print(f"LocalCluster({workers} workers) up in {time.perf_counter() - started:.2f} s")
            measure(f"LocalCluster, {workers} worker(s)", lambda out: uuvlmi.campaign(args.spec, out=out, client=client), args.repeat, workers)

if __name__ == "__main__":
    main()

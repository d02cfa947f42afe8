"""Tick overhead: µs per node per tick, icedock's executive against bare py_trees on the same tree.

    .venv/bin/python benchmarks/bench_tick.py [--ticks 2000] [--repeats 5]

Two trees of 31 nodes, every node ticked on every tick:
  wide: a Sequence of 10 Fallbacks, each [AlwaysFailure, AlwaysSuccess]
        (py_trees: Sequence(memory=True) of Selector(memory=False) of [Failure, Success])
  deep: 30 nested Inverters over AlwaysSuccess (py_trees: decorators.Inverter over Success)
"icedock tick" is Executive.tick() (wake-up loop, root reset); "icedock root" ticks the root
generator directly, like py_trees' tick_once().  Best of --repeats runs.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import py_trees
from icedock.missions import load
from icedock.missions.executive import Executive

WIDE = (
    "trees:\n  Main:\n    Sequence:\n" + "      - Fallback: [AlwaysFailure, AlwaysSuccess]\n" * 10
)
DEEP = "trees:\n  Main: " + "{Inverter: {child: " * 30 + "AlwaysSuccess" + "}}" * 30 + "\n"


def bare_wide() -> py_trees.behaviour.Behaviour:
    return py_trees.composites.Sequence(
        "Main",
        memory=True,
        children=[
            py_trees.composites.Selector(
                f"F{i}",
                memory=False,
                children=[py_trees.behaviours.Failure("f"), py_trees.behaviours.Success("s")],
            )
            for i in range(10)
        ],
    )


def bare_deep() -> py_trees.behaviour.Behaviour:
    node: py_trees.behaviour.Behaviour = py_trees.behaviours.Success("s")
    for i in range(30):
        node = py_trees.decorators.Inverter(f"I{i}", node)
    return node


def best_us_per_tick(fn, ticks: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(ticks):
            fn()
        best = min(best, (time.perf_counter() - start) / ticks)
    return best * 1e6


def root_tick(root):
    def tick():
        for _ in root.tick():
            pass

    return tick


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print("µs per node per tick")
    print(f"{'tree':6} {'nodes':>5} {'py_trees':>10} {'icedock root':>13} {'icedock tick':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, text, bare in (("wide", WIDE, bare_wide), ("deep", DEEP, bare_deep)):
            path = Path(tmp) / f"{label}.yaml"
            path.write_text(text)
            with Executive(load(path)) as ex:
                reference = bare()
                nodes = sum(1 for _ in reference.iterate())
                assert nodes == sum(1 for _ in ex.root.iterate())
                timings = [
                    best_us_per_tick(f, args.ticks, args.repeats) / nodes
                    for f in (reference.tick_once, root_tick(ex.root), ex.tick)
                ]
                print(
                    f"{label:6} {nodes:5d} {timings[0]:10.2f} {timings[1]:13.2f} {timings[2]:13.2f}"
                )


if __name__ == "__main__":
    main()

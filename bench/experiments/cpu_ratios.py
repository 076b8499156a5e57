"""Ratios of each method's solve CPU to toppra N=1000 from a pytest-benchmark JSON file.

Run: ``.venv/bin/python -m toppbench.experiments.cpu_ratios results/cpu/benchmark.json`` (``make
bench-cpu`` does); writes ``ratios.md`` next to the JSON file and prints it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main(path: str) -> int:
    if not Path(path).is_file():
        print(f"benchmark JSON: no file {path!r} (`make bench-cpu` writes results/cpu/benchmark.json)", file=sys.stderr)
        return 2
    data = json.loads(Path(path).read_text())
    rows, rounds = {}, {}
    for bench in data["benchmarks"]:
        info = bench["extra_info"]
        label = info["method"] + (f" N={info['grid']}" if info["grid"] else "")
        rows[(info["problem"], label)] = bench["stats"]["median"]
        rounds[(info["problem"], label)] = int(bench["stats"]["rounds"])
    lines = ["| problem | method | rounds | median setup + solve CPU (s) | ratio to toppra N=1000 "
             "| ratio to toppra-viscous N=1000 |",
             "| --- | --- | --- | --- | --- | --- |"]
    for (problem, label), value in sorted(rows.items()):
        ratios = []
        for reference in ("toppra N=1000", "toppra-viscous N=1000"):
            base = rows.get((problem, reference))
            ratios.append(f"{value / base:.2f}" if base else "–")
        lines.append(f"| {problem} | {label} | {rounds[(problem, label)]} | {value:.4f} | {ratios[0]} | {ratios[1]} |")
    machine = data.get("machine_info", {})
    cpu = machine.get("cpu", {}).get("brand_raw", "?")
    text = (f"CPU time (`time.process_time` around `solve`, setup included; the median of each case's rounds) from"
            f" `make bench-cpu` on {cpu}, {data.get('datetime', '?')}.\n\n" + "\n".join(lines) + "\n")
    (Path(path).parent / "ratios.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "results/cpu/benchmark.json"))

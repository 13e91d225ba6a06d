"""Fig. 9 (modulus against porosity) from Python: the runs of a preset of
configs/repro/fig9-<preset>.toml through mcasim, the relative moduli per porosity, the paper's
laws fitted to them, and a plot. The same runs, arithmetic and fits as `cargo xtask
reproduce-fig9 --preset <preset>`, so the numbers agree with its fits.json.

    python examples/python/fig9_quick.py [--preset quick] [--json out.json] [--plot fig9.png]
"""

import argparse
import json
import math
import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

import mcasim

ROOT = Path(__file__).resolve().parents[2]
# the laws of the paper's Fig. 9 and the porosity range each is fitted over
LAWS = [("power", (0.0, 0.5)), ("exp", (0.0, 0.2)), ("shifted-power", (0.2, 0.65))]


def size_for(preset, c):
    for s in preset["sizes"]:
        if c <= s["max_porosity"] + 1e-12:
            return s
    return preset["sizes"][-1]


def runs(preset):
    """(id, overrides): one solid brick per size, then every porosity and seed at its size."""
    sizes = []
    for c in preset["porosities"]:
        s = size_for(preset, c)
        if (s["base"], s["height"]) not in sizes:
            sizes.append((s["base"], s["height"]))
    out = [(f"solid_b{b}", [f"sample.base={b}", f"sample.height={h}", "sample.porosity=0"]) for b, h in sizes]
    for c in preset["porosities"]:
        if c == 0.0:
            continue
        s = size_for(preset, c)
        for seed in preset["seeds"]:
            out.append((f"c{round(c * 1000):03}_s{seed}", [f"sample.base={s['base']}", f"sample.height={s['height']}", f"sample.porosity={c!r}", f"sample.seed={seed}"]))
    return out


def relative_by_porosity(summaries):
    """(porosity, mean E/E0, sd, n), E0 the solid brick of the same size; sums in run order."""
    reference = {}
    for s in summaries:
        if s["porosity"] == 0.0:
            reference[(s["sample"]["base"], s["sample"]["height"])] = s["e_eff_pa"]
    groups = {}
    for s in summaries:
        key = (s["sample"]["base"], s["sample"]["height"])
        if key in reference:
            groups.setdefault(round(s["sample"]["porosity_target"] * 1e6), []).append(s["e_eff_pa"] / reference[key])
    points = []
    for c in sorted(groups):
        v = groups[c]
        total = 0.0
        for x in v:  # left to right, as the Rust side sums (not math.fsum, not 3.12's sum())
            total += x
        mean = total / len(v)
        sq = 0.0
        for x in v:
            sq += (x - mean) ** 2
        sd = math.sqrt(sq / (len(v) - 1)) if len(v) > 1 else 0.0
        points.append((c / 1e6, mean, sd, len(v)))
    return points


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--json", type=Path, help="write the points and fits here")
    ap.add_argument("--plot", type=Path, help="write the figure here (needs matplotlib)")
    args = ap.parse_args()
    preset = tomllib.loads((ROOT / "configs" / "repro" / f"fig9-{args.preset}.toml").read_text())

    summaries = []
    for run_id, sets in runs(preset):
        result = mcasim.run(preset["scene"], sets + ["run.solver=static"])
        if not result.complete:
            sys.exit(f"{run_id}: {result.summary.get('error')}")
        summaries.append(result.summary)
    points = relative_by_porosity(summaries)

    fits = {}
    for law, (lo, hi) in LAWS:
        sel = [p for p in points if lo - 1e-12 <= p[0] <= hi + 1e-12 and p[1] > 0.0]
        try:
            f = mcasim.fit_law(law, [p[0] for p in sel], [p[1] for p in sel], log=True)
            fits[law] = {"params": dict(zip(f["names"], f["params"].tolist())), "stderr": dict(zip(f["names"], f["stderr"].tolist()))}
        except mcasim.InputError as e:
            fits[law] = {"error": str(e)}
    out = {"preset": args.preset, "points": [{"porosity": c, "mean": m, "sd": sd, "n": n} for c, m, sd, n in points], "fits": fits}
    text = json.dumps(out, indent=2)
    if args.json:
        args.json.write_text(text)
    print(text)

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        c = np.array([p[0] for p in points])
        fig, ax = plt.subplots(figsize=(3.5, 2.6), dpi=300)
        ax.errorbar(c, [p[1] for p in points], yerr=[p[2] for p in points], fmt="o", ms=3, capsize=2, label="MCA (mean ± sd)")
        grid = np.linspace(0, 0.6, 121)
        ax.plot(grid, (1 - grid / 0.7213) ** 1.9026, "k--", lw=1, label="paper, Eq. 15")
        ax.set_xlabel("porosity C")
        ax.set_ylabel("E / E0")
        ax.set_yscale("log")
        ax.legend(frameon=False, fontsize=7)
        fig.tight_layout()
        fig.savefig(args.plot)


if __name__ == "__main__":
    main()

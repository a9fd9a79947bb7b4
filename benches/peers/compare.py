#!/usr/bin/env python3
"""Peer benchmark for gepdem's symbolic regression.

For each target column of a campaign data set, one seeded random split
(2/3 train, 1/3 validation) is shared by every tool; each tool then gets the
same wall-time budget on the training rows and is scored by R² on the
validation rows. Tools: gepdem (`gepdem regress --preset thorough`), gplearn,
geppy (GEP-RNC) and pyoperon.

Run through run.sh, which prepares the Python environment and builds gepdem.
"""

import argparse
import contextlib
import io
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time
import traceback
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.metrics import r2_score

REPO = Path(__file__).resolve().parents[2]
TARGETS = ["tensile_strength_mpa", "secant_modulus_mpa", "peak_strain"]
TOOLS = ["gepdem", "gplearn", "geppy", "pyoperon"]
PEERS = TOOLS[1:]
VERSIONED = ["gplearn", "geppy", "deap", "pyoperon", "sympy", "numpy", "pandas", "scikit-learn"]


# --------------------------------------------------------------------------
# Data


def load_dataset(path):
    """Rows with status `ok`; inputs are the columns between `seed` and `status`."""
    frame = pd.read_csv(path)
    columns = list(frame.columns)
    for required in ("seed", "status"):
        if required not in columns:
            sys.exit(f"{path}: no `{required}` column, so the input columns cannot be found")
    inputs = columns[columns.index("seed") + 1 : columns.index("status")]
    if not inputs:
        sys.exit(f"{path}: no columns between `seed` and `status`")
    ok = frame["status"].astype(str).str.strip() == "ok"
    return frame[ok].reset_index(drop=True), inputs


def split(frame, seed, train_fraction=2 / 3):
    """One seeded permutation: the first 2/3 train, the rest validate."""
    order = np.random.default_rng(seed).permutation(len(frame))
    n_train = int(round(train_fraction * len(frame)))
    return frame.iloc[order[:n_train]], frame.iloc[order[n_train:]]


# --------------------------------------------------------------------------
# Protected primitives shared by the Python GP peers, so that every peer
# searches roughly the function set of gepdem's `thorough` preset
# (+ − × ÷, exp, ln, sqrt, square, tanh, atan). All work element-wise on
# numpy arrays and never return inf/NaN for finite input.


def p_div(a, b):
    with np.errstate(all="ignore"):
        return np.where(np.abs(b) > 1e-10, np.divide(a, b), 1.0)


def p_exp(a):
    # Clipped so that nested exponentials cannot overflow to inf.
    return np.exp(np.clip(a, -50.0, 50.0))


def p_log(a):
    with np.errstate(all="ignore"):
        return np.where(np.abs(a) > 1e-10, np.log(np.abs(a)), 0.0)


def p_sqrt(a):
    return np.sqrt(np.abs(a))


def square(a):
    return np.clip(a, -1e150, 1e150) ** 2


def tanh(a):
    return np.tanh(a)


def atan(a):
    return np.arctan(a)


def link_sum(*genes):
    """geppy's gene linker: the sum of all gene outputs."""
    return sum(genes)


# --------------------------------------------------------------------------
# Tools. Each runner takes the training and validation frames and returns a
# dict with at least `r2` (validation R²). The caller times it and sets
# ctx.deadline (start + budget) first, so that imports and set-up count
# against the budget of the Python peers as process start-up does for gepdem.


def validation_r2(y_true, y_pred):
    y_pred = np.broadcast_to(np.asarray(y_pred, dtype=float), np.shape(y_true))
    bad = int(np.count_nonzero(~np.isfinite(y_pred)))
    if bad:
        raise RuntimeError(f"model predicts non-finite values on {bad} validation rows")
    return float(r2_score(y_true, y_pred))


def run_gepdem(ctx, target, train, validation, inputs):
    out = ctx.workdir / target / "gepdem"
    cmd = [
        str(ctx.gepdem),
        "regress",
        "--data", str(ctx.workdir / target / "train.csv"),
        "--validation", str(ctx.workdir / target / "validation.csv"),
        "--target", target,
        "--inputs", ",".join(inputs),
        "--preset", "thorough",
        "--seconds", f"{ctx.seconds:g}",
        "--seed", str(ctx.seed),
        "--out", str(out),
    ]
    log = ctx.workdir / target / "gepdem.log"
    with open(log, "w") as handle:
        done = subprocess.run(cmd, stdout=handle, stderr=subprocess.STDOUT)
    if done.returncode != 0:
        tail = log.read_text().strip().splitlines()[-5:]
        raise RuntimeError(f"gepdem exited {done.returncode}: " + " | ".join(tail))
    model = json.loads((out / "model.json").read_text())
    return {
        "r2": float(model["r2_validation"]),
        "node_evals_per_s": float(model["search"]["node_evaluations_per_second"]),
        "model": model.get("expression", ""),
    }


def run_gplearn(ctx, target, train, validation, inputs):
    from gplearn.functions import make_function
    from gplearn.genetic import SymbolicRegressor

    X, y = train[inputs].to_numpy(float), train[target].to_numpy(float)
    # gplearn fits y directly (no linear scaling) with constants in [-1, 1];
    # standardising y lets it work on every target's scale alike.
    mean, std = y.mean(), y.std() or 1.0
    functions = ["add", "sub", "mul", "div", "log", "sqrt", "inv"] + [
        make_function(function=f, name=f.__name__, arity=1) for f in (p_exp, square, tanh, atan)
    ]
    model = SymbolicRegressor(
        population_size=1000,
        generations=1,
        tournament_size=20,
        function_set=functions,
        metric="mse",
        p_crossover=0.7,
        p_subtree_mutation=0.1,
        p_hoist_mutation=0.05,
        p_point_mutation=0.1,
        parsimony_coefficient=0.001,
        feature_names=list(inputs),
        warm_start=True,
        # One process: on a few hundred rows joblib's per-generation start-up
        # costs more than a second core gains (measured 16 vs 12 generations
        # in 5 s on 2 cores).
        n_jobs=1,
        random_state=ctx.seed,
    )
    # gplearn has no time limit: grow the run one generation at a time
    # (warm_start keeps the population) until the budget is spent.
    generations = 0
    while time.perf_counter() < ctx.deadline:
        generations += 1
        model.set_params(generations=generations)
        model.fit(X, (y - mean) / std)
    prediction = model.predict(validation[inputs].to_numpy(float)) * std + mean
    return {
        "r2": validation_r2(validation[target].to_numpy(float), prediction),
        "generations": generations,
        "model": str(model._program),
    }


def run_geppy(ctx, target, train, validation, inputs):
    # geppy prints a notice about the optional graphviz module on import.
    with contextlib.redirect_stdout(io.StringIO()):
        import geppy as gep
    from deap import base, creator, tools

    random.seed(ctx.seed)
    np.random.seed(ctx.seed)

    pset = gep.PrimitiveSet("Main", input_names=list(inputs))
    for function in (np.add, np.subtract, np.multiply, p_div):
        pset.add_function(function, 2)
    for function in (p_exp, p_log, p_sqrt, square, tanh, atan):
        pset.add_function(function, 1)
    pset.add_rnc_terminal()

    # deap's creator registers classes globally; create them once per process.
    if not hasattr(creator, "PeerFitnessMin"):
        creator.create("PeerFitnessMin", base.Fitness, weights=(-1.0,))
        creator.create("PeerIndividual", gep.Chromosome, fitness=creator.PeerFitnessMin, a=float, b=float)

    # Sizes as in gepdem's thorough preset: population 100, head 8, 4 genes
    # linked by +, 10 random constants per gene drawn from [-10, 10].
    toolbox = gep.Toolbox()
    toolbox.register("rnc_gen", random.uniform, a=-10.0, b=10.0)
    toolbox.register("gene_gen", gep.GeneDc, pset=pset, head_length=8, rnc_gen=toolbox.rnc_gen, rnc_array_length=10)
    toolbox.register("individual", creator.PeerIndividual, gene_gen=toolbox.gene_gen, n_genes=4, linker=link_sum)
    toolbox.register("population", tools.initRepeat, list, toolbox.individual)
    toolbox.register("compile", gep.compile_, pset=pset)

    columns = [train[name].to_numpy(float) for name in inputs]
    y = train[target].to_numpy(float)

    def raw_output(individual, cols):
        with np.errstate(all="ignore"):
            value = toolbox.compile(individual)(*cols)
        # A gene without inputs evaluates to a scalar.
        return np.broadcast_to(np.asarray(value, dtype=float), cols[0].shape)

    def evaluate(individual):
        # Fitness is the MSE after the least-squares linear scaling a·f + b,
        # the same scaling gepdem's thorough preset uses.
        f = raw_output(individual, columns)
        if not np.all(np.isfinite(f)):
            individual.a, individual.b = 0.0, float(y.mean())
            return (math.inf,)
        spread = f.var()
        a = float(np.mean((f - f.mean()) * (y - y.mean())) / spread) if spread > 1e-12 else 0.0
        b = float(y.mean() - a * f.mean())
        individual.a, individual.b = a, b
        return (float(np.mean((a * f + b - y) ** 2)),)

    toolbox.register("evaluate", evaluate)
    toolbox.register("select", tools.selTournament, tournsize=3)
    # Operators and rates in the manner of geppy's GEP-RNC example.
    toolbox.register("mut_uniform", gep.mutate_uniform, pset=pset, ind_pb=0.05, pb=1)
    toolbox.register("mut_invert", gep.invert, pb=0.1)
    toolbox.register("mut_is_transpose", gep.is_transpose, pb=0.1)
    toolbox.register("mut_ris_transpose", gep.ris_transpose, pb=0.1)
    toolbox.register("mut_gene_transpose", gep.gene_transpose, pb=0.1)
    toolbox.register("cx_1p", gep.crossover_one_point, pb=0.3)
    toolbox.register("cx_2p", gep.crossover_two_point, pb=0.2)
    toolbox.register("cx_gene", gep.crossover_gene, pb=0.1)
    toolbox.register("mut_dc", gep.mutate_uniform_dc, ind_pb=0.05, pb=1)
    toolbox.register("mut_invert_dc", gep.invert_dc, pb=0.1)
    toolbox.register("mut_transpose_dc", gep.transpose_dc, pb=0.1)
    toolbox.register("mut_rnc_array_dc", gep.mutate_rnc_array_dc, rnc_gen=toolbox.rnc_gen, ind_pb="0.5p", pb=1)

    population = toolbox.population(n=100)
    best = tools.HallOfFame(1)
    # gep_simple with one generation per call returns an evaluated population,
    # so calling it repeatedly continues the same run; stop when time is up.
    generations = 0
    while time.perf_counter() < ctx.deadline:
        population, _ = gep.gep_simple(population, toolbox, n_generations=1, n_elites=1, hall_of_fame=best, verbose=False)
        generations += 1
    champion = best[0]
    f = raw_output(champion, [validation[name].to_numpy(float) for name in inputs])
    return {
        "r2": validation_r2(validation[target].to_numpy(float), champion.a * f + champion.b),
        "generations": generations,
        "model": f"{champion.a:.6g} * ({' + '.join(str(gene) for gene in champion)}) + {champion.b:.6g}",
    }


def run_pyoperon(ctx, target, train, validation, inputs):
    from pyoperon.sklearn import SymbolicRegressor

    model = SymbolicRegressor(
        allowed_symbols="add,sub,mul,div,exp,logabs,sqrtabs,square,tanh,atan,constant,variable",
        optimizer_iterations=10,
        max_length=50,
        # Time is the only limit that should bind.
        generations=10**9,
        max_evaluations=10**15,
        max_time=max(1, int(round(ctx.deadline - time.perf_counter()))),
        n_threads=ctx.threads,
        random_state=ctx.seed,
    )
    # pyoperon 0.6.2 evaluates in float32 and then fails to fit the final
    # linear scaling against a float64 target, so hand it float32 data.
    model.fit(train[inputs].to_numpy(np.float32), train[target].to_numpy(np.float32))
    prediction = model.predict(validation[inputs].to_numpy(np.float32))
    return {
        "r2": validation_r2(validation[target].to_numpy(float), prediction),
        "generations": model.stats_.get("generations"),
        "model": model.get_model_string(model.model_, 4, list(inputs)) if hasattr(model, "get_model_string") else "",
    }


RUNNERS = {"gepdem": run_gepdem, "gplearn": run_gplearn, "geppy": run_geppy, "pyoperon": run_pyoperon}


# --------------------------------------------------------------------------
# Reporting


def package_version(name):
    try:
        return version(name)
    except PackageNotFoundError:
        return "missing"


def fmt(value, spec):
    """Format a number, or a right-aligned dash when there is none."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-".rjust(int(spec.split(".")[0]))
    return format(value, spec)


def print_table(rows):
    header = f"{'target':<22} {'tool':<9} {'R² validation':>13} {'wall s':>7} {'GEP node evals/s':>16}  note"
    print(header)
    print("-" * len(header))
    for row in rows:
        note = f"error: {row['error']}" if row["error"] else (f"{row['generations']} generations" if row["generations"] else "")
        print(
            f"{row['target']:<22} {row['tool']:<9} {fmt(row['r2_validation'], '13.4f')} "
            f"{fmt(row['wall_seconds'], '7.1f')} {fmt(row['node_evaluations_per_second'], '16.3e')}  {note}"
        )


def print_differences(rows, targets):
    """gepdem minus each peer, with the README's goal for that peer."""
    print("\nDifferences in validation R² (gepdem minus peer):")
    for target in targets:
        by_tool = {r["tool"]: r["r2_validation"] for r in rows if r["target"] == target}
        ours = by_tool.get("gepdem")
        parts = []
        for peer in PEERS:
            if peer not in by_tool:
                continue
            theirs = by_tool[peer]
            if ours is None or theirs is None or math.isnan(ours) or math.isnan(theirs):
                parts.append(f"{peer} n/a")
                continue
            diff = ours - theirs
            # Goals: at least gplearn and geppy; within 0.02 of pyoperon.
            floor = -0.02 if peer == "pyoperon" else 0.0
            parts.append(f"{peer} {diff:+.4f} ({'goal met' if diff >= floor else 'goal missed'})")
        print(f"  {target:<22} " + ";  ".join(parts))


# --------------------------------------------------------------------------


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=REPO / "docs/bulk300/dataset.csv", help="campaign data set CSV")
    parser.add_argument("--targets", default=",".join(TARGETS), help="comma-separated target columns")
    parser.add_argument("--tools", default=",".join(TOOLS), help="comma-separated subset of " + ",".join(TOOLS))
    parser.add_argument("--seconds", type=float, default=60.0, help="wall-time budget per tool and target")
    parser.add_argument("--seed", type=int, default=1, help="seed of the split and of every tool")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="threads for pyoperon (gepdem uses all cores)")
    parser.add_argument("--gepdem", type=Path, default=REPO / "target/release/gepdem", help="gepdem binary")
    parser.add_argument("--workdir", type=Path, help="where splits and gepdem outputs go (default: a new temp dir)")
    parser.add_argument("--out", type=Path, default=Path("/tmp/gepdem-peers/results.csv"), help="results CSV")
    ctx = parser.parse_args()

    targets = [t.strip() for t in ctx.targets.split(",") if t.strip()]
    tools = [t.strip() for t in ctx.tools.split(",") if t.strip()]
    unknown = [t for t in tools if t not in RUNNERS]
    if unknown:
        sys.exit(f"unknown tools: {', '.join(unknown)} (choose from {', '.join(TOOLS)})")

    frame, inputs = load_dataset(ctx.data)
    missing = [t for t in targets if t not in frame.columns]
    if missing:
        sys.exit(f"{ctx.data}: no target column(s) {', '.join(missing)}")
    ctx.workdir = ctx.workdir or Path(tempfile.mkdtemp(prefix="gepdem-peers-"))
    print(f"data {ctx.data}: {len(frame)} ok rows; inputs {', '.join(inputs)}")
    print("versions: " + ", ".join(f"{name} {package_version(name)}" for name in VERSIONED))
    print(f"budget {ctx.seconds:g} s per tool and target; seed {ctx.seed}; work dir {ctx.workdir}\n", flush=True)

    rows = []
    for target in targets:
        train, validation = split(frame.dropna(subset=[target]), ctx.seed)
        (ctx.workdir / target).mkdir(parents=True, exist_ok=True)
        train[inputs + [target]].to_csv(ctx.workdir / target / "train.csv", index=False)
        validation[inputs + [target]].to_csv(ctx.workdir / target / "validation.csv", index=False)
        for tool in tools:
            print(f"[{target}] {tool}: {len(train)} train / {len(validation)} validation rows ...", flush=True)
            row = {"target": target, "tool": tool, "r2_validation": math.nan, "wall_seconds": math.nan,
                   "node_evaluations_per_second": None, "generations": None, "error": ""}
            start = time.perf_counter()
            ctx.deadline = start + ctx.seconds
            try:
                result = RUNNERS[tool](ctx, target, train, validation, inputs)
                row["r2_validation"] = result["r2"]
                row["node_evaluations_per_second"] = result.get("node_evals_per_s")
                row["generations"] = result.get("generations")
                model = result.get("model", "")
                model = model if len(model) <= 160 else model[:157] + "..."
                print(f"    R² validation {result['r2']:.4f}; model {model}", flush=True)
            except Exception as error:  # one peer failing must not stop the others
                row["error"] = f"{type(error).__name__}: {error}".replace("\n", " ")
                traceback.print_exc()
                print(f"    failed: {row['error']}", flush=True)
            row["wall_seconds"] = time.perf_counter() - start
            rows.append(row)
        print()

    print_table(rows)
    print_differences(rows, targets)

    ctx.out.parent.mkdir(parents=True, exist_ok=True)
    table = pd.DataFrame(rows)
    table["generations"] = table["generations"].astype("Int64")
    columns = ["target", "tool", "r2_validation", "wall_seconds", "node_evaluations_per_second", "generations", "error"]
    table[columns].to_csv(ctx.out, index=False)
    print(f"\nwrote {ctx.out}")


if __name__ == "__main__":
    main()

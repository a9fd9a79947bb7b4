#!/usr/bin/env python3
"""Builds a gepdem experiments folder from a public tension series of 3M VHB 4910
(an acrylic foam tape, a soft adhesive used to bond glass and panels) at three
rates: Chongran Zhao, VHB4910_data, https://github.com/Chongran-Zhao/VHB4910_data.

That repository states no licence, so gepdem does not ship its data: this
script fetches it (git clone) or reads a copy you already have, and writes

  OUT/manifest.toml         three UT tests, one per rate (0.01/s for calibration,
                            0.03/s for validation, where the diagnosis looks for
                            the gap, and 0.05/s held out, the independent check
                            of its verdict), specimen 22 mm x 1 mm over
                            an 80 mm gauge, as the data set's figure gives them
  OUT/ut_<rate>_<stretch>.csv
                            time_s, displacement_mm, load_n: each loading–unloading
                            test's loading branch, as the machine wrote it, up to its
                            turn at stretch 1.5, 2.0, 2.5 or 3.0

Usage:
  python3 scripts/vhb4910_experiments.py --out vhb4910            # clones from GitHub
  python3 scripts/vhb4910_experiments.py --source PATH --out vhb4910
PATH is a checkout, or a bare git directory, of the repository.
"""

import argparse
import csv
import io
import os
import subprocess
import sys
import tempfile

REPOSITORY = "https://github.com/Chongran-Zhao/VHB4910_data"
FOLDER = "uniaxial-loading-unloading/original_data"
# The free length (gauge) of the specimen, mm: stretch = 1 + displacement/80 (the data set's README).
GAUGE_MM = 80.0
WIDTH_MM = 22.0
THICKNESS_MM = 1.0
# Strain rate (1/s) -> role; the grip speed is rate x gauge.
RATES = {"0d01": ("0.01", "calibration"), "0d03": ("0.03", "validation"), "0d05": ("0.05", "held_out")}


def reader(source):
    """A function name -> bytes of a file of the repository, and the list of its files."""
    if os.path.isdir(os.path.join(source, FOLDER)):
        def read(name):
            with open(os.path.join(source, FOLDER, name), "rb") as f:
                return f.read()
        return read, sorted(os.listdir(os.path.join(source, FOLDER)))
    git = ["git", "--git-dir", source]
    names = subprocess.run(git + ["ls-tree", "--name-only", "HEAD", FOLDER + "/"], check=True,
                           capture_output=True, text=True).stdout.split()
    def read(name):
        return subprocess.run(git + ["show", f"HEAD:{FOLDER}/{name}"], check=True, capture_output=True).stdout
    return read, sorted(os.path.basename(n) for n in names)


def loading_branch(raw):
    """(time s, displacement mm, load N) rows up to the largest displacement."""
    text = raw.decode("gbk", errors="replace")
    rows = []
    for r in csv.reader(io.StringIO(text)):
        try:
            if len(r) >= 3:
                rows.append(tuple(float(v) for v in r[:3]))
        except (ValueError, IndexError):
            continue  # the two header rows: names and units, in Chinese
    turn = max(range(len(rows)), key=lambda k: rows[k][1])
    return rows[: turn + 1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", help="a checkout or bare git directory of the data set (default: clone it)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        source = args.source
        if source is None:
            source = os.path.join(tmp, "VHB4910_data")
            subprocess.run(["git", "clone", "--quiet", "--depth", "1", REPOSITORY, source], check=True)
        read, names = reader(source)
        os.makedirs(args.out, exist_ok=True)
        tests = {}
        for name in names:
            stem = name[:-4]
            rate = stem.split("_")[0]
            if not name.endswith(".csv") or rate not in RATES:
                continue
            rows = loading_branch(read(name))
            out_name = f"ut_{stem}.csv"
            with open(os.path.join(args.out, out_name), "w") as f:
                f.write(f"# {REPOSITORY}, {FOLDER}/{name}: the loading branch, as recorded\n")
                f.write("time_s,displacement_mm,load_n\n")
                for t, d, p in rows:
                    f.write(f"{t},{d},{p}\n")
            tests.setdefault(rate, []).append(out_name)
        if set(tests) != set(RATES):
            sys.exit(f"error: {source} lacks some rates: found {sorted(tests)}, need {sorted(RATES)}")
        with open(os.path.join(args.out, "manifest.toml"), "w") as f:
            f.write(f'description = "3M VHB 4910 in uniaxial tension at three rates ({REPOSITORY})"\n')
            for rate, (label, role) in RATES.items():
                speed = float(label) * GAUGE_MM * 1e-3
                f.write(f"\n[tests.ut_{label.replace('.', 'p')}_per_s]\ntest = \"ut\"\nrole = \"{role}\"\n")
                f.write(f"loading_rate_m_s = {speed:.6g}   # {label}/s over the {GAUGE_MM:g} mm gauge\n")
                f.write(f"specimens = [{', '.join(repr(n).replace(chr(39), chr(34)) for n in tests[rate])}]\n")
                f.write(f"specimen = {{ width_mm = {WIDTH_MM}, thickness_mm = {THICKNESS_MM}, "
                        f"gauge_length_mm = {GAUGE_MM} }}\n")
    print(f"wrote {args.out}/manifest.toml and {sum(len(v) for v in tests.values())} specimen files")


if __name__ == "__main__":
    main()

#!/usr/bin/env bash
# Regenerates docs/gep-bulk/: GEP models of the 300-sample bulk campaign
# (paper and thorough presets), their sensitivity, and a closed-loop calibration.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release
bin=target/release/gepdem
out=docs/gep-bulk
for preset in paper thorough; do
    for t in tensile_strength_mpa secant_modulus_mpa peak_strain; do
        extra=()
        [ "$preset" = thorough ] && extra=(--generations 400)
        $bin regress --data docs/bulk300/dataset.csv --target "$t" --preset "$preset" "${extra[@]}" --out "$out/$preset/$t"
    done
done
$bin sensitivity --models "$out/thorough" --out "$out/sensitivity"
# Closed loop: targets from a DE run at a point no campaign sample has (packing seed 7).
$bin simulate --test ut --seed 7 --out /tmp/gepdem-closed-loop-truth \
    --set sb_emod_mpa=3.0 --set sb_kratio=5.0 --set sb_rmul=1.2 --set sb_ref_str_mpa=5.0 \
    --set rmin_mm=0.12 --set alpha_a=1.25 --set beta=0.5
python3 - <<'PY' > "$out/closed-loop-targets.toml"
import json
p = json.load(open("/tmp/gepdem-closed-loop-truth/result.json"))["properties"]
print("# properties of a DE run at E_m 3, K 5, m 1.2, f_r 5, r_min 0.12, alpha_a 1.25, beta 0.5 (seed 7)")
print("[targets]")
for k in ("tensile_strength_mpa", "peak_strain", "secant_modulus_mpa"):
    print(f"{k} = {p[k]}")
PY
$bin calibrate --targets "$out/closed-loop-targets.toml" --models "$out/thorough" --verify --out "$out/closed-loop"
rm -rf "$out/closed-loop/verify"

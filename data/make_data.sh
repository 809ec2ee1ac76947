#!/usr/bin/env bash
# Re-creates the bundled synthetic media with the released `matcal synth` command.
# Truth: each FILE has FILE.truth.json beside it; data/manifest.json lists the
# parameters each file was rendered with (what `matcal demo` compares against).
set -euo pipefail
cd "$(dirname "$0")"
S=specimens
F=${FORCE:+--force}
# Mold Star 30 (opaque blue), E = 1.0 MPa; a slightly tilted camera with mild lens distortion.
matcal synth sag   $S/moldstar30_sag.toml     --E 1.0e6 --seed 1 --noise 2 --tilt-deg 2 1 --k1 -0.02 --out moldstar30_sag.jpg $F
# Decays: Rayleigh alpha = 0.2 1/s, beta = 1e-3 s (contract convention: beta on the material stiffness).
matcal synth decay $S/moldstar30_decay95.toml --E 1.0e6 --rayleigh 0.2 0.001 --release-mm 11.5 --duration 5 --size 800x450 --seed 2 --noise 2 --out moldstar30_decay95.mp4 $F
matcal synth decay $S/moldstar30_decay85.toml --E 1.0e6 --rayleigh 0.2 0.001 --release-mm 10 --duration 5 --size 800x450 --seed 3 --noise 2 --out moldstar30_decay85.mp4 $F
# Ecoflex 30 (white translucent), E = 72 kPa.
matcal synth sag   $S/ecoflex30_sag.toml      --E 72e3 --seed 4 --noise 2 --out ecoflex30_sag.jpg $F
matcal synth decay $S/ecoflex30_decay63.toml  --E 72e3 --rayleigh 0.015 0.0015 --release-mm 8 --duration 5 --size 800x450 --seed 5 --noise 2 --out ecoflex30_decay63.mp4 $F

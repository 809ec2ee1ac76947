#!/usr/bin/env bash
# Calibration records the FSI cases read, made from the bundled data with the released commands.
set -euo pipefail
cd "$(dirname "$0")/.."
D=data; S=data/specimens; C=calibrations
F=${FORCE:+--force}
# Mold Star 30: E from the sag photo, then Rayleigh alpha/beta jointly from two free lengths.
matcal fit-modulus $D/moldstar30_sag.jpg --specimen $S/moldstar30_sag.toml --out $C/moldstar30/modulus $F
matcal fit-damping $D/moldstar30_decay95.mp4 $D/moldstar30_decay85.mp4 \
    --specimen $S/moldstar30_decay95.toml --specimen $S/moldstar30_decay85.toml \
    --modulus $C/moldstar30/modulus/calibration.json --model rayleigh --out $C/moldstar30/damping $F
# Ecoflex 30: E from the sag photo (translucent strip).
matcal fit-modulus $D/ecoflex30_sag.jpg --specimen $S/ecoflex30_sag.toml --out $C/ecoflex30/modulus $F

#!/usr/bin/env bash
# Regenerates the Octave reference fixtures in crates/gearbounce-core/tests/fixtures from the book's
# two listings in ../shared/reference. The book case is run as printed; the
# other cases edit the listing's constants (load, frequency, geometry, slice
# and line counts, time step) with sed before running it. Needs GNU Octave:
#   apt-get install -y --no-install-recommends octave
# CI does not run this: the outputs are committed.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
ref=${GEARBOUNCE_REFERENCE:-$here/../shared/reference}
out=$here/crates/gearbounce-core/tests/fixtures
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$out"

# variant NAME SED-SCRIPT: a copy of smith_single.m with the edits, as NAME.m
variant() {
  local name=$1 edits=$2
  sed -e "s/function smith_single(/function $name(/" -e "$edits" "$ref/smith_single.m" >"$work/$name.m"
}

cd "$work"
cp "$ref/smith_single.m" "$ref/smith_sweep.m" .

# 1. The book's own case (Fig. 5.3 and 5.4).
octave --no-gui -q --eval "smith_single(3000, 800, '$out/book_3000N_800Hz')"

# 2. Another load and a frequency that is not a whole number of steps.
octave --no-gui -q --eval "smith_single(1500, 1234, '$out/case_1500N_1234Hz')"

# 3. Other geometry: 80 mm face, 4.5 mm module (base pitch 14.76 mm), steeper
#    helix, more relief starting later, less misalignment, softer teeth,
#    15 slices on 3 contact lines, heavy load.
variant geom15x3 '
s/facew=0.105;bpitch=0.0177;/facew=0.08;bpitch=0.01476;/
s/misalig=40e-6;bprlf=25e-6;/misalig=15e-6;bprlf=40e-6;/
s/strelief = 0.2;/strelief = 0.25;/
s/tanbhelx=0.18;tthst = 1.4e10;/tanbhelx=0.25;tthst = 1.2e10;/
s/tthdamp = 1e5;/tthdamp = 8e4;/
s/(1:21)/(1:15)/
s/ones(1,21)/ones(1,15)/
s/zeros(1,21)/zeros(1,15)/
s/x = ss - 11\*hor;/x = ss - 8*hor;/
s/slicew=facew\/21/slicew=facew\/15/
s/misalig\*x\/21/misalig*x\/15/
s/contl = 1:4/contl = 1:3/
s/(contl-3)/(contl-2)/
'
octave --no-gui -q --eval "geom15x3(10000, 450, '$out/geom15x3_10000N_450Hz')"

# 4. A spur pair (no helix) on 20 slices (even count: offsets are halves) and
#    2 contact lines, other masses and stiffnesses, half the time step, 30 meshes.
variant spur20x2 '
s/sp = 2e7; sw = 6e7; mp = 30; mw = 70;/sp = 3e7; sw = 5e7; mp = 25; mw = 60;/
s/Kpr=4e6;Kwr=1.5e7;Iprr = 20;Iwrr=90;/Kpr=6e6;Kwr=1.2e7;Iprr = 15;Iwrr=80;/
s/kk = round(20000\/freq);/kk = round(40000\/freq);/
s/timint = 5e-5 ;/timint = 2.5e-5 ;/
s/tanbhelx=0.18;/tanbhelx=0;/
s/(1:21)/(1:20)/
s/ones(1,21)/ones(1,20)/
s/zeros(1,21)/zeros(1,20)/
s/x = ss - 11\*hor;/x = ss - 10.5*hor;/
s/slicew=facew\/21/slicew=facew\/20/
s/misalig\*x\/21/misalig*x\/20/
s/contl = 1:4/contl = 1:2/
s/(contl-3)/(contl-2)/
'
octave --no-gui -q --eval "spur20x2(5000, 600, '$out/spur20x2_5000N_600Hz', 30)"

# 5. The book's sweep at its own load and at twice that load.
octave --no-gui -q --eval "smith_sweep(3000, '$out/book_sweep_3000N.csv')"
octave --no-gui -q --eval "smith_sweep(6000, '$out/book_sweep_6000N.csv')"
ls -l "$out"

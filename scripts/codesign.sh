#!/usr/bin/env bash
# Co-design of one model value with the gains: the default (frontier) campaign with one more
# bound in [search.bounds], a value of the model searched beside the 21 gains, and its run's
# held-out test and envelope (the tuned table on its own model against Table 1 on the base
# model). Writes docs/src/results/codesign-NAME.md. What it answers: which model value moves the
# envelope, and how far.
#
#   scripts/codesign.sh [VALUE LO HI [RUN_DIR]]
#   default: model.hip_motor.torque_limit 2.0 4.0 codesign-hip (the model's value is 2 N·m)
#
# One run per master seed of SEEDS (default "1 2"), into RUN_DIR-seedN; a finished one is reused
# (its summary is printed again). Environment: NAME (the page's name, default the value's last
# part), QUADCPG (the binary; default target/release/quadcpg, built if missing), PRESET (the
# campaign, default frontier; with another the page is codesign-NAME-PRESET.md), SUFFIX
# (appended to the page's name, for another range).
# About 3 minutes per seed on a 2-core machine (frontier).
set -euo pipefail
VALUE=${1:-model.hip_motor.torque_limit}
LO=${2:-2.0}
HI=${3:-4.0}
RUN=$(realpath -m "${4:-codesign-hip}")
NAME=${NAME:-${VALUE##*.}}
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
cd "$(dirname "$0")/.."
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
. scripts/stamp.sh
SEEDS=${SEEDS:-"1 2"}
PRESET=${PRESET:-frontier}
out=docs/src/results/codesign-$NAME
[ "$PRESET" = frontier ] || out=$out-$PRESET
out=$out${SUFFIX:+-$SUFFIX}.md
{
    echo "<!-- written by scripts/codesign.sh $VALUE $LO $HI (SEEDS=\"$SEEDS\" PRESET=$PRESET); commit $rev; $machine -->"
    echo "# Co-design: \`$VALUE\` searched with the gains"
    echo
    echo "The campaign \`--preset $PRESET\` with"
    echo "\`\"$VALUE\" = [$LO, $HI]\` added to its \`[search.bounds]\`, once per master seed. Each"
    echo "run's summary: the envelope's 90% edges (its starts per point as it says; a knee on the ground a fall) of"
    echo "the tuned table on its own model against Table 1 on the built-in one, then both on the"
    echo "campaign's 2000 held-out episodes; then the same seed's run without the co-design."
} > "$out"
for seed in $SEEDS; do
    dir="$RUN-seed$seed"
    campaign="$dir.campaign.toml"
    "$Q" optimize --preset "$PRESET" --print-default |
        sed -e "s/^name = \"$PRESET\"/name = \"$PRESET-$NAME\"/" -e "s/^seed = .*/seed = $seed/" \
            -e "/^\\[search.bounds\\]/a \"$VALUE\" = [$LO, $HI]" > "$campaign"
    if [ -s "$dir/best.toml" ]; then
        "$Q" optimize --out "$dir" --resume > "$dir.summary" 2> /dev/null
    else
        rm -rf "$dir"
        "$Q" optimize "$campaign" --out "$dir" > "$dir.summary"
    fi
    # The same seed without the co-design (the default campaign as it is), for the comparison.
    base="$dir-base"
    if [ -s "$base/best.toml" ]; then
        "$Q" optimize --out "$base" --resume > "$base.summary" 2> /dev/null
    else
        rm -rf "$base"
        "$Q" optimize --preset "$PRESET" --print-default | sed -e "s/^seed = .*/seed = $seed/" > "$base.campaign.toml"
        "$Q" optimize "$base.campaign.toml" --out "$base" > "$base.summary"
    fi
    chosen=$(grep -m1 "co-designed $VALUE" "$dir/best.toml" | sed 's/^# co-designed //; s/ (the whole.*//')
    {
        echo
        echo "## Master seed $seed: the search chose $chosen"
        echo
        echo '```text'
        grep -v '^throughput\|^tuned table\|^report\|^campaign ' "$dir.summary"
        echo '```'
        echo
        echo "Without the co-design (the same seed, the model's value; the same held-out episodes):"
        echo
        echo '```text'
        grep -v '^throughput\|^tuned table\|^report\|^campaign ' "$base.summary"
        echo '```'
        echo
        echo "The paper's terrains, 256 starts each (seed 101, 20 s, a knee on the ground a fall):"
        echo "success rate of the co-designed table on its model, and of Table 1 on the built-in one."
        echo
        echo "| terrain | co-designed | Table 1 |"
        echo "| --- | --- | --- |"
        for t in flat slope:12 slope:-12 step:0.03 bumps:0.03 course; do
            rates=()
            for g in tuned table1; do
                args=(simulate --terrain "$t" --batch 256 --seed 101 --duration 20 --backend cpu
                    --knee-falls --json)
                [ "$g" = tuned ] && args+=(--gains "$dir/best.toml" --model "$dir/best.model.toml")
                rates+=("$("$Q" "${args[@]}" | python3 -c "import json, sys
s = json.load(sys.stdin)['summary']['success_rate']
print('%.1f%%' % (100 * s))")")
            done
            echo "| $t | ${rates[0]} | ${rates[1]} |"
        done
    } >> "$out"
done
# The long campaign's co-designed table and model ship in docs/, for a robot with that hip.
if [ "$PRESET" = frontier-long ] && [ "$VALUE" = model.hip_motor.torque_limit ]; then
    dir="$RUN-seed${SEEDS%% *}"
    ship=frontier-hip${SUFFIX:+-$SUFFIX}
    for f in best.toml:$ship-best.toml best.model.toml:$ship-model.toml; do
        {
            echo "# Written by scripts/codesign.sh $VALUE $LO $HI (PRESET=$PRESET) from ${dir##*/}/${f%%:*};"
            echo "# its figures: docs/src/results/codesign-$NAME-$PRESET.md. Use the two files together."
            cat "$dir/${f%%:*}"
        } > "docs/${f##*:}"
    done
    echo >> "$out"
    echo "Seed ${SEEDS%% *}'s table and model: [\`docs/$ship-best.toml\`](../../$ship-best.toml) with" >> "$out"
    echo "[\`docs/$ship-model.toml\`](../../$ship-model.toml) (\`--gains\` and \`--model\`)." >> "$out"
fi
echo "codesign.sh: wrote $out" >&2

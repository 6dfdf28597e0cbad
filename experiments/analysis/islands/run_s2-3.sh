cd "$(dirname "$0")/../../.."
for seed in 2 3; do
  for cfg in "single:--pop 32" "seeds4:--pop 32 --seeds 4" "islands4:--pop 32 --islands 4 --migrate-every 5"; do
    name=${cfg%%:*}_s$seed; args=${cfg#*:}
    .venv/bin/python experiments/coevolve.py $args --seed $seed --generations 30 --out /tmp/isl/$name --no-render --no-progress > /tmp/isl/$name.log 2>&1
  done
done
echo ALLDONE > /tmp/isl/done
# then, in /tmp/isl: python experiments/analysis/first_walker.py --json first_walker.json single_s2=single_s2.log ... islands4_s3=islands4_s3.log

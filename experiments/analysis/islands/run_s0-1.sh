cd "$(dirname "$0")/../../.."
for seed in 0 1; do
  for cfg in "single:--pop 32" "seeds4:--pop 32 --seeds 4" "islands4:--pop 32 --islands 4 --migrate-every 5"; do
    name=${cfg%%:*}_s$seed; args=${cfg#*:}
    .venv/bin/python experiments/coevolve.py $args --seed $seed --generations 30 --out /tmp/isl/$name --no-render --no-progress > /tmp/isl/$name.log 2>&1
  done
done
echo ALLDONE > /tmp/isl/done

cd "$(dirname "$0")/../../.."
for s in 0 1; do
  rm -rf /tmp/tfw/pop100_s$s /tmp/tfw/cache_s$s; mkdir -p /tmp/tfw
  start=$(date +%s.%N)
  JAX_COMPILATION_CACHE_DIR=/tmp/tfw/cache_s$s .venv/bin/python experiments/coevolve.py --pop 100 --seed $s --generations 40 \
    --out /tmp/tfw/pop100_s$s --no-render --no-progress > /tmp/tfw/pop100_s$s.log 2>&1
  end=$(date +%s.%N)
  echo "seed $s: command wall $(echo "$end - $start" | bc) s" >> /tmp/tfw/walls.txt
done
cd "$(dirname "$0")/../../.."
while pgrep -f tfw.sh > /dev/null; do sleep 10; done
for s in 0 1; do
  JAX_COMPILATION_CACHE_DIR=/tmp/tfw/cache_s$s .venv/bin/python experiments/coevolve.py --resume /tmp/tfw/pop100_s$s --generations 100 \
    --no-render --no-progress > /tmp/tfw/pop100_s${s}_resume.log 2>&1
done

# seeds 2 and 3 (70 generations, then --resume to 100)
cd "$(dirname "$0")/../../.."
for s in 2 3; do
  rm -rf /tmp/tfw2/pop100_s$s /tmp/tfw2/cache_s$s
  start=$(date +%s.%N)
  JAX_COMPILATION_CACHE_DIR=/tmp/tfw2/cache_s$s .venv/bin/python experiments/coevolve.py --pop 100 --seed $s --generations 70 \
    --out /tmp/tfw2/pop100_s$s --no-render --no-progress > /tmp/tfw2/pop100_s$s.log 2>&1
  end=$(date +%s.%N)
  echo "seed $s: command wall $(echo "$end - $start" | bc) s" >> /tmp/tfw2/walls.txt
done
for s in 2 3; do
  start=$(date +%s.%N)
  JAX_COMPILATION_CACHE_DIR=/tmp/tfw2/cache_s$s .venv/bin/python experiments/coevolve.py --resume /tmp/tfw2/pop100_s$s --generations 100 \
    --no-render --no-progress > /tmp/tfw2/pop100_s${s}_resume.log 2>&1
  end=$(date +%s.%N)
  echo "seed $s resume: command wall $(echo "$end - $start" | bc) s" >> /tmp/tfw2/walls.txt
done

# best/ chosen again among 8 candidates replayed alone (the copies' best/selection.csv is
# committed as pop100_s0/selection.csv and pop100_s1/selection.csv)
for s in 0 1; do
  .venv/bin/python experiments/analysis/first_walker/choose_best.py /tmp/tfw/pop100_s$s /tmp/rechoose/s$s
done

# seed 1 continued from its rechosen copy (generation 100) to 300 generations, with one stage of
# batch compaction (pop100_s1_300/; history.csv holds all 300 generations)
cp -r /tmp/rechoose/s1 /tmp/s1_300
.venv/bin/python experiments/coevolve.py --resume /tmp/s1_300 --generations 300 --compaction 1 \
  --no-progress --no-render > /tmp/s1_300.log 2>&1

#!/usr/bin/env bash
# The online-training curve (issue 19, item 3): a 4-hunter swarm with `swarm-launch --train`
# runs for MINUTES, starting from START (default policies/planner.safetensors, the first
# shipped policy and the one with the most contacts: a weak start to improve on); the trainer writes every
# agent's actor as a policy file every ACTORS_EVERY updates (DIR/trainer/actors/); then each
# snapshot, and the start policy, is scored with
#   swarm eval planner --policy FILE --episodes EPISODES --seed EVAL_SEED
# next to apf and straight, and the curve is written as OUT/online_curve.json and drawn with
# `swarm plot --online OUT/online_curve.json --out OUT` (OUT/online_learning.png).
#
#   scripts/online_curve.sh                          # 10 minutes, into target/online-curve
#   MINUTES=20 OUT=/tmp/c SKIP_BUILD=1 scripts/online_curve.sh
#   SKIP_TRAIN=1 OUT=/tmp/c scripts/online_curve.sh  # score and draw an existing run again
#
# The hunt never ends by itself ([world] max_iterations 100000, [capture] radius 0.01) and
# is stopped with `swarm-ctl stop` after MINUTES. The robots compute the task reward of
# policies/train-safe.toml (contact penalty 2.0) and the learner uses its learning rates
# (ACTOR_LR, CRITIC_LR, default 1e-3; SHARED=1: one actor and one critic for every robot,
# `[train.learner] shared`);
# the update schedule is batch 1024, one update per UPDATE_EVERY (default 100) joint
# transitions after LEARNING_STARTS (default 25,600), the actors held for the first
# CRITIC_WARMUP updates (unset: the trainer's default). The robots explore with Gaussian noise
# of σ NOISE_START decaying linearly to NOISE_END over NOISE_DECAY ticks (unset: the
# `[train]` defaults, 0.5 → 0.05 over 400,000). Training seed SEED (default 1); the scores use
# the tuning seeds (EVAL_SEED 0).
# Everything random flows from SEED, but the swarm is unpaced: how many transitions arrive
# between two updates depends on the machine, so two runs do not give the same actors.
set -euo pipefail
cd "$(dirname "$0")/.."
MINUTES="${MINUTES:-10}"
OUT="${OUT:-target/online-curve}"
SEED="${SEED:-1}"
EVAL_SEED="${EVAL_SEED:-0}"
EPISODES="${EPISODES:-300}"
ACTORS_EVERY="${ACTORS_EVERY:-1000}"
CHECKPOINT_EVERY="${CHECKPOINT_EVERY:-5000}"
START="${START:-policies/planner.safetensors}"
LEARNING_STARTS="${LEARNING_STARTS:-25600}"
UPDATE_EVERY="${UPDATE_EVERY:-100}"
CRITIC_WARMUP="${CRITIC_WARMUP:-}"
NOISE_START="${NOISE_START:-}"
NOISE_END="${NOISE_END:-}"
NOISE_DECAY="${NOISE_DECAY:-}"
ACTOR_LR="${ACTOR_LR:-0.001}"
CRITIC_LR="${CRITIC_LR:-0.001}"
SHARED="${SHARED:-}"
# A shared learner's agents are one actor: score agent 0 only.
if [ -n "$SHARED" ]; then AGENTS="${AGENTS:-0}"; else AGENTS="${AGENTS:-0 1 2 3}"; fi
[ -n "${SKIP_BUILD:-}" ] || cargo build --release --workspace
BIN=target/release
mkdir -p "$OUT"
if [ -z "${SKIP_TRAIN:-}" ]; then
  if [ -e "$OUT/trainer" ]; then
    echo "online_curve: $OUT/trainer exists (a later launch would resume it); remove it first" >&2
    exit 2
  fi
  {
    echo "# scripts/online_curve.sh: the online run's configuration"
    [ -z "$START" ] || printf '[maddpg]\npolicy = "%s"\n' "$START"
    echo "[train]"
    [ -z "$NOISE_START" ] || echo "noise_start = $NOISE_START"
    [ -z "$NOISE_END" ] || echo "noise_end = $NOISE_END"
    [ -z "$NOISE_DECAY" ] || echo "noise_decay_steps = $NOISE_DECAY"
    cat <<'EOF'
[world]
max_iterations = 100000
[capture]
radius = 0.01
[train.reward]
contact = 2.0
[train.learner]
EOF
    echo "actor_lr = $ACTOR_LR"
    echo "critic_lr = $CRITIC_LR"
    [ -z "$SHARED" ] || echo "shared = true"
    echo "learning_starts = $LEARNING_STARTS"
    echo "update_every = $UPDATE_EVERY"
    [ -z "$CRITIC_WARMUP" ] || echo "critic_warmup = $CRITIC_WARMUP"
  } >"$OUT/online.toml"

  ID="online-curve-$$"
  echo "online_curve: training for $MINUTES min (swarm id $ID, seed $SEED) into $OUT/trainer" >&2
  START_S=$(date +%s)
  "$BIN/swarm-launch" --swarm-id "$ID" --hunters 4 --seed "$SEED" --config "$OUT/online.toml" \
    --train --train-dir "$OUT/trainer" --actors-every "$ACTORS_EVERY" \
    --checkpoint-every "$CHECKPOINT_EVERY" --json --quiet >"$OUT/launch.json" &
  LAUNCH=$!
  trap 'kill "$LAUNCH" 2>/dev/null || true' EXIT
  sleep $((MINUTES * 60))
  "$BIN/swarm-ctl" --swarm-id "$ID" stop >/dev/null
  wait "$LAUNCH" || true
  trap - EXIT
  END_S=$(date +%s)
  echo "$START_S $END_S" >"$OUT/wall.txt"
  echo "$MINUTES" >"$OUT/minutes.txt"
fi
read -r START_S END_S <"$OUT/wall.txt"

score() { # FILE|"" PLANNER -> one `swarm eval planner --json` line
  local policy=()
  [ -z "$1" ] || policy=(--policy "$1")
  "$BIN/swarm" eval planner "${policy[@]}" --planner "$2" --episodes "$EPISODES" \
    --seed "$EVAL_SEED" --json
}
EVAL="$OUT/eval"
mkdir -p "$EVAL"
score "" apf >"$EVAL/apf.json"
score "" straight >"$EVAL/straight.json"
if [ -n "$START" ]; then score "$START" maddpg >"$EVAL/start.json"; else score "" maddpg >"$EVAL/start.json"; fi
for f in "$OUT"/trainer/actors/u*-agent*.safetensors; do
  [ -e "$f" ] || continue
  agent="${f##*-agent}"
  agent="${agent%.safetensors}"
  case " $AGENTS " in *" $agent "*) ;; *) continue ;; esac
  stem="$(basename "$f" .safetensors)"
  score "$f" maddpg >"$EVAL/$stem.json"
done

[ -e "$OUT/minutes.txt" ] || echo "$MINUTES" >"$OUT/minutes.txt"
python3 - "$OUT" "$START_S" "$END_S" "$(cat "$OUT/minutes.txt")" "$SEED" "$EVAL_SEED" "$EPISODES" <<'EOF'
import glob, json, os, re, sys
out, start_s, end_s, minutes, seed, eval_seed, episodes = sys.argv[1:]
start_s, end_s = int(start_s), int(end_s)
def planner(path):
    r = json.load(open(path))
    p = r["planners"][0]
    return {"success": p["success_rate"], "contacts": p["contacts_per_episode"],
            "path_ratio": p["path_ratio"]}
launch = json.load(open(f"{out}/launch.json"))
trainer = launch.get("trainer") or {}
points = []
start = planner(f"{out}/eval/start.json")
for agent in sorted({int(m) for m in re.findall(r"agent(\d+)\.json", " ".join(os.listdir(f"{out}/eval")))}):
    points.append(dict(agent=agent, updates=0, joints=0, minutes=0.0, **start))
for path in sorted(glob.glob(f"{out}/eval/u*-agent*.json")):
    m = re.search(r"u(\d+)-agent(\d+)\.json$", path)
    updates, agent = int(m.group(1)), int(m.group(2))
    policy = f"{out}/trainer/actors/u{updates:08}-agent{agent}"
    meta = json.load(open(policy + ".json"))["meta"]
    made = os.path.getmtime(policy + ".safetensors")
    points.append(dict(agent=agent, updates=updates, joints=meta["step"],
                       minutes=round((made - start_s) / 60, 2), **planner(path)))
report = {
    "command": f"scripts/online_curve.sh (MINUTES={minutes} SEED={seed}; see online.toml)",
    "config": open(f"{out}/online.toml").read(),
    "eval": f"swarm eval planner --policy FILE --episodes {episodes} --seed {eval_seed}",
    "seed": int(seed), "minutes": round((end_s - start_s) / 60), "wall_s": end_s - start_s,
    "trainer": {k: trainer.get(k) for k in ["updates", "updates_this_run", "joints",
        "updates_skipped", "lost_parts", "received_parts", "learner_overflow", "replay_len", "finished",
        "updates_per_s_learning", "joints_per_s"]},
    "baselines": {"apf": planner(f"{out}/eval/apf.json"),
                  "straight": planner(f"{out}/eval/straight.json")},
    "points": points,
}
json.dump(report, open(f"{out}/online_curve.json", "w"), indent=1)
print(f"{'agent':>5} {'updates':>8} {'minutes':>7} {'success':>8} {'contacts':>9} {'path':>6}")
for p in sorted(points, key=lambda p: (p["agent"], p["updates"])):
    print(f"{p['agent']:>5} {p['updates']:>8} {p['minutes']:>7.2f} {p['success']:>8.3f} "
          f"{p['contacts']:>9.3f} {p['path_ratio'] or 0:>6.3f}")
for k, b in report["baselines"].items():
    print(f"{k:>14} {'':>7} {b['success']:>8.3f} {b['contacts']:>9.3f} {b['path_ratio'] or 0:>6.3f}")
print("trainer:", json.dumps(report["trainer"]))
EOF
"$BIN/swarm" plot --online "$OUT/online_curve.json" --out "$OUT"

#!/usr/bin/env bash
# Publish a bag's messages (and its /clock) with their recorded types and QoS, at the recorded pace.
# usage: scripts/play.sh BAG [--rate X] [--topics T1 T2 ...] [--loop] [--wait] [--wait-for TOPIC=N ...]
set -euo pipefail
usage() { echo "usage: scripts/play.sh BAG [--rate X] [--topics T ...] [--loop] [--wait] [--wait-for TOPIC=N ...]" >&2; exit 2; }
(($# >= 1)) || usage
bag=$1; shift
[[ -f "$bag/metadata.yaml" ]] || { echo "play.sh: '$bag' is not a rosbag2 directory (no metadata.yaml)" >&2; exit 2; }
# A double-quoted YAML scalar: rcl parses -p values as YAML, and a path may hold ' #' or ': '.
yq() { local s=${1//\\/\\\\}; s=${s//\"/\\\"}; printf '"%s"' "$s"; }
args=(-p "bag:=$(yq "$(cd "$bag" && pwd)")")
waits=()
while (($#)); do
  case $1 in
    --rate) (($# >= 2)) || usage; [[ $2 =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "play.sh: --rate '$2' is not a positive number" >&2; exit 2; }
            r=$2; [[ $r == *.* ]] || r="$r.0"; args+=(-p "rate:=$r"); shift 2 ;;
    --loop) args+=(-p loop:=true); shift ;;
    --wait) args+=(-p wait_for_subscribers:=true); shift ;;
    --wait-for) (($# >= 2)) || usage; [[ $2 =~ ^/[^=]+=[0-9]+$ ]] || { echo "play.sh: --wait-for '$2' is not TOPIC=N" >&2; exit 2; }
                waits+=("\"$2\""); shift 2 ;;
    --topics) shift; t=(); while (($#)) && [[ $1 != --* ]]; do t+=("\"$1\""); shift; done
              ((${#t[@]})) || usage; args+=(-p "topics:=[$(IFS=,; echo "${t[*]}")]") ;;
    *) echo "play.sh: unknown option '$1'" >&2; usage ;;
  esac
done
((${#waits[@]})) && args+=(-p wait_for_subscribers:=true -p "wait_for:=[$(IFS=,; echo "${waits[*]}")]")
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
exec "$SPILL_ROOT/install/swarm_tools/lib/swarm_tools/player" --ros-args "${args[@]}"

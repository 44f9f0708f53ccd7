#!/usr/bin/env bash
# Downloads and unpacks ICL-NUIM "TUM RGB-D compatible PNG" (frei_png) sequences from the
# dataset's official site (Handa et al., ICRA 2014; CC BY 3.0) for use as icl:<dir> sources.
#   datasets/download_icl_nuim.sh [dest] [sequence ...]
#   sequences: living_room_traj0..3 (default: living_room_traj0), office_traj0..3
# Needs network access; nothing here is used by the tests.
set -euo pipefail
dest="${1:-$HOME/datasets/icl_nuim}"
shift || true
sequences=("$@")
[ ${#sequences[@]} -gt 0 ] || sequences=(living_room_traj0)
base="https://www.doc.ic.ac.uk/~ahanda"
mkdir -p "$dest"
for seq in "${sequences[@]}"; do
  case "$seq" in
    living_room_traj[0-3]) archive="${seq}_frei_png.tar.gz"; gt="livingRoom${seq: -1}.gt.freiburg" ;;
    office_traj[0-3]) archive="traj${seq: -1}_frei_png.tar.gz"; gt="traj${seq: -1}.gt.freiburg" ;;
    *) echo "unknown sequence '$seq' (living_room_traj0..3, office_traj0..3)" >&2; exit 2 ;;
  esac
  dir="$dest/$seq"
  mkdir -p "$dir"
  echo "downloading $archive into $dir"
  curl -fL --retry 3 -o "$dir/$archive" "$base/$archive"
  tar -xzf "$dir/$archive" -C "$dir"
  rm -f "$dir/$archive"
  curl -fL --retry 3 -o "$dir/$gt" "$base/VaFRIC/$gt" || echo "note: ground truth $gt not fetched"
  echo "ready: remote_server --source icl:$dir"
done

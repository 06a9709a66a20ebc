#!/usr/bin/env bash
# `make demo`: the main jobs on the bundled samples. Each command is echoed, then run.
set -euo pipefail
BIN=${1:-.venv/bin}
export PATH="$BIN:$PATH"
run() { printf '\n$ %s\n' "$*"; eval "$@"; }

echo "== Converting rotations (degrees, active, column vectors; quaternions w x y z) =="
run xft rot euler quat 90 0 0
run xft rot euler quat 30 45 60 --order ZYX --xyzw
run "printf '10 20 30\n40 50 60\n' | xft rot euler quat --format csv"
run xft rot quat euler 0.7071068 0 0.7071068 0 --order xyz
run xft rot euler euler 10 20 30 --order xyz --to-order ZYZ
run xft rot euler matrix 0 0 90
run xft rot matrix axis-angle 0 -1 0 1 0 0 0 0 1
run xft rot slerp 1 0 0 0 0.7071068 0 0.7071068 0 --steps 4
run xft rot explain euler 30 45 60 --order ZYX

echo
echo "== Inspecting world matrices (samples/robot_arm.yaml) =="
run xft tree samples/robot_arm.yaml
run xft world samples/robot_arm.yaml
run xft world samples/robot_arm.yaml /base/shoulder/elbow --decompose --format json
run xft relative samples/robot_arm.yaml /base/shoulder/elbow/gripper /base
run xft explain samples/robot_arm.yaml /base/shoulder/elbow/gripper
run "xft check samples/check_me.yaml || true"

echo
echo "== glTF and URDF are scenes too: an animated crane (seconds), a posed robot arm =="
run xft tree samples/crane.gltf --time 5
run xft world samples/crane.gltf /crane/tower/jib --time 5 --precision 4
run xft world samples/arm6.urdf "'/**/forearm_link'" --joint shoulder_pan=90,shoulder_lift=45 --precision 3
run "printf 'shoulder_pan,elbow\\n0,0\\n90,-45\\n' | xft world samples/arm6.urdf tool0 --joints-stream --precision 3"
run xft apply samples/arm6.urdf -o out/arm6.glb --merge --joint shoulder_lift=30 --overwrite
run xft convert samples/crane.gltf out/crane.usda --time 5 --overwrite
run xft world out/crane.usda /crane/tower/jib --precision 4

echo
echo "== Baking the robot arm's meshes into one file, and the scene into USD =="
run xft apply samples/robot_arm.yaml -o out/ --merge --to glb --overwrite
run xft convert samples/robot_arm.yaml out/robot_arm.usda --overwrite
run xft world out/robot_arm.usda /base/shoulder/elbow/gripper

echo
echo "== Batch-transforming assets: Y-up centimetres -> Z-up metres, into out/assets =="
run xft batch "'samples/assets/**/*'" -o out/assets --up-from Y --up-to Z --units-from cm --units-to m -j 2 --overwrite --report out/assets-report.json

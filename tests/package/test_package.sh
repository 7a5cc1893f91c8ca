#!/usr/bin/env bash
# The Debian package from this build tree (ctest label `slow`): scripts/package (cpack + lintian,
# no errors), the file name, the control fields, the file list, the unit files through
# `systemd-analyze verify`, and the installed binaries from the unpacked tree (`dpkg-deb -x`)
# against rig-sim with the installed example configuration: a full calibration passes from the
# installed layout, procedures and table profile found in the tree's share/rig.
#   tests/package/test_package.sh SOURCE_DIR BUILD_DIR VERSION
set -euo pipefail
src=$1 build=$2 version=$3
work=$(mktemp -d "${TMPDIR:-/tmp}/rig-package-test.XXXXXX")
sim_pid="" rigd_pid=""
cleanup() {
  [ -n "$rigd_pid" ] && kill "$rigd_pid" 2>/dev/null && wait "$rigd_pid" 2>/dev/null || true
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null && wait "$sim_pid" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
wait_for() {  # wait_for SECONDS COMMAND...
  local deadline=$((SECONDS + $1)); shift
  until "$@"; do [ $SECONDS -lt $deadline ] || return 1; sleep 0.1; done
}

echo "== package"
deb=$(RIG_PACKAGE_CONFIGURE=no BUILD_DIR="$build" "$src/scripts/package" --out "$work/out" | tail -n 1)
arch=$(dpkg --print-architecture)
[ "$(basename "$deb")" = "rig_${version}_${arch}.deb" ] || fail "package named $(basename "$deb")"

echo "== control fields"
field() { dpkg-deb -f "$deb" "$1"; }
[ "$(field Package)" = rig ] || fail "Package: $(field Package)"
[ "$(field Version)" = "$version" ] || fail "Version: $(field Version)"
[ "$(field Architecture)" = "$arch" ] || fail "Architecture: $(field Architecture)"
[ -n "$(field Maintainer)" ] || fail "no Maintainer"
for dep in adduser python3 libsystemd0 libmodbus5 libc6 libstdc++6; do   # shlibdeps and the scripts
  field Depends | grep -q "\b$dep\b" || fail "Depends lacks $dep: $(field Depends)"
done
dpkg-deb --ctrl-tarfile "$deb" | tar -t | sed 's|^\./||' | sort >"$work/control.txt"
for f in control md5sums conffiles postinst prerm postrm; do
  grep -qx "$f" "$work/control.txt" || fail "control archive lacks $f"
done
dpkg-deb -e "$deb" "$work/DEBIAN"
[ "$(cat "$work/DEBIAN/conffiles")" = /etc/rig/rigd.yaml ] || fail "conffiles: $(cat "$work/DEBIAN/conffiles")"
grep -q 'adduser --system' "$work/DEBIAN/postinst" && grep -q dialout "$work/DEBIAN/postinst" ||
  fail "postinst does not create the rig user in dialout"

echo "== file list"
dpkg-deb -c "$deb" | awk '{print $NF}' | sed 's|^\./|/|' >"$work/files.txt"
for f in /usr/bin/rigd /usr/bin/rigctl /usr/bin/rig-sim /etc/rig/rigd.yaml \
         /lib/systemd/system/rigd.service /lib/systemd/system/rig-sim.service \
         /usr/share/man/man1/rigd.1.gz /usr/share/man/man1/rigctl.1.gz /usr/share/man/man1/rig-sim.1.gz \
         /usr/share/bash-completion/completions/rigctl /usr/share/doc/rig/copyright \
         /usr/share/doc/rig/changelog.gz /usr/share/doc/rig/README.md /usr/share/doc/rig/install.md \
         /usr/share/rig/procedures/full-calibration.yaml /usr/share/rig/tables/generic-3axis.yaml \
         /usr/share/rig/examples/rig-sim.yaml /usr/share/rig/examples/sim.yaml \
         /usr/lib/python3/dist-packages/rigclient/__init__.py; do
  grep -qx "$f" "$work/files.txt" || fail "the package lacks $f"
done
! grep -E '\.(a|o|cmake|h|hpp)$|/include/' "$work/files.txt" || fail "build files in the package"

echo "== unpack, unit files"
tree="$work/tree"
dpkg-deb -x "$deb" "$tree"
mkdir -p "$work/units"
for u in rigd rig-sim; do   # the commands as installed, in the unpacked tree
  sed "s|/usr/bin/|$tree/usr/bin/|g" "$tree/lib/systemd/system/$u.service" >"$work/units/$u.service"
done
out=$(systemd-analyze verify --man=no "$work/units/rigd.service" "$work/units/rig-sim.service" 2>&1) ||
  fail "systemd-analyze verify: $out"
[ -z "$out" ] || fail "systemd-analyze verify: $out"
grep -qx 'Type=notify' "$tree/lib/systemd/system/rigd.service" || fail "rigd.service is not Type=notify"
"$tree/usr/bin/rigd" --check-config "$tree/etc/rig/rigd.yaml" >/dev/null ||
  fail "the installed /etc/rig/rigd.yaml does not check"
zcat "$tree/usr/share/man/man1/rigd.1.gz" | sed 's/\\-/-/g' | grep -q -- '--check-config' ||
  fail "rigd.1 does not document --check-config"

echo "== installed binaries against rig-sim, installed example configuration"
bin="$tree/usr/bin" examples="$tree/usr/share/rig/examples"
cd "$work"   # no procedures/ or config/ here: everything comes from the tree
"$bin/rig-sim" --config "$examples/sim.yaml" --modbus-port 0 --can-port 0 --state-dir "$work/sim" \
  >"$work/rig-sim.out" 2>"$work/rig-sim.log" &
sim_pid=$!
wait_for 20 grep -q '^rig-sim ready' "$work/rig-sim.out" || fail "rig-sim: $(cat "$work/rig-sim.log")"
ready=$(grep '^rig-sim ready' "$work/rig-sim.out")
modbus_port=$(sed -n 's/.* modbus=[^ ]*:\([0-9]*\).*/\1/p' <<<"$ready")
can_port=$(sed -n 's/.* can=[^ ]*:\([0-9]*\).*/\1/p' <<<"$ready")
# Only the ports change: the profile stays `tables/generic-3axis.yaml`, found in share/rig.
sed -e "s|port: 1502|port: $modbus_port|g" -e "s|port: 29536|port: $can_port|" \
  "$examples/rig-sim.yaml" >"$work/rigd.yaml"
"$bin/rigd" --check-config "$work/rigd.yaml" | grep -q "$tree/usr/share/rig/tables/generic-3axis.yaml" ||
  fail "the profile was not found in the installed share/rig"
"$bin/rigd" --config "$work/rigd.yaml" --socket "$work/rigd.sock" --sessions "$work/sessions" \
  >"$work/rigd.log" 2>&1 &
rigd_pid=$!
wait_for 20 "$bin/rigctl" --socket "$work/rigd.sock" status >/dev/null 2>&1 || fail "rigd: $(cat "$work/rigd.log")"
set +e
"$bin/rigctl" --socket "$work/rigd.sock" run full-calibration.yaml --json >"$work/run.json" 2>"$work/run.err"
rc=$?
set -e
outcome=$(python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).read().strip().splitlines()[-1]).get("outcome"))' "$work/run.json" 2>/dev/null || true)
[ $rc -eq 0 ] && [ "$outcome" = pass ] ||
  fail "full calibration from the installed layout: rc $rc outcome '$outcome': $(tail -5 "$work/run.err") $(tail -20 "$work/rigd.log")"
echo "PASS: $(basename "$deb"), full calibration from the unpacked tree passed"

#!/bin/sh
# Installs the Debian 12 packages libanchordem needs, if any is missing (apt-get; root).
PKGS="libgsl-dev libsuitesparse-dev libglpk-dev check pkg-config gnuplot-nox"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "deps: installing$missing" >&2
if [ "$(id -u)" != 0 ]; then
  echo "deps: missing packages:$missing — run 'make deps' as root (apt-get install)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq && apt-get install -y -qq $missing >/dev/null || {
  echo "deps: apt-get install$missing failed" >&2; exit 1; }

#!/usr/bin/env bash
# scripts/netns_setup.sh — what `tsquad launch --hosts netns` needs (docs/network.md), as root:
#   Debian packages: iproute2 (ip netns, veth, bridge), iptables (NFQUEUE rules in the host
#   namespaces: this kernel has no nftables `queue` expression, iptables-nft's NFQUEUE target
#   works), nftables (`nft list ruleset`: the tests check the root namespace is unchanged),
#   libnetfilter-queue-dev + gcc (to build netfilterqueue);
#   PyPI: requirements-netns.txt into the project's venv.
# Without root it says what is missing and exits 2. Safe to run again (installs only what lacks).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${TSQUAD_VENV:-$ROOT/.venv}"
need=()
command -v ip >/dev/null 2>&1 || need+=(iproute2)
command -v iptables >/dev/null 2>&1 || need+=(iptables)
command -v nft >/dev/null 2>&1 || need+=(nftables)
[ -e /usr/include/libnetfilter_queue/libnetfilter_queue.h ] || need+=(libnetfilter-queue-dev)
command -v gcc >/dev/null 2>&1 || need+=(gcc)
if [ "${#need[@]}" -gt 0 ]; then
  if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "netns_setup: missing Debian packages ${need[*]}; install them as root (apt-get install ${need[*]})" >&2
    exit 2
  fi
  echo "netns_setup: installing ${need[*]}" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi
if [ ! -x "$VENV/bin/python" ]; then
  source "$ROOT/scripts/env.sh"      # creates the venv
fi
if ! "$VENV/bin/python" -c "import netfilterqueue" >/dev/null 2>&1; then
  echo "netns_setup: installing requirements-netns.txt into $VENV" >&2
  "$VENV/bin/python" -m pip install -q -r "$ROOT/requirements-netns.txt" 2>&1 | { grep -v "^WARNING: Location 'file:" || true; } >&2
fi
"$VENV/bin/python" -c "import netfilterqueue" && echo "netns_setup: ready" >&2

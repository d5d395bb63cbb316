#!/usr/bin/env bash
# The system tools the end-to-end suite drives, from the distribution's packages: tmux (the
# heli-gcs demo in a terminal), socat (serial links over pseudo-terminal pairs) and iproute2
# (network namespaces and tc netem for lossy-link tests) and iptables (the same impairment
# through netfilter where the kernel has no sch_netem). Installs what is missing when it can
# (root, or sudo without a password); otherwise fails loudly naming the command to run. A
# missing tool must fail the suite, never skip tests.
set -euo pipefail

declare -A package=([tmux]=tmux [socat]=socat [ip]=iproute2 [tc]=iproute2 [iptables]=iptables)
missing=()
for tool in "${!package[@]}"; do
    command -v "$tool" >/dev/null 2>&1 || missing+=("${package[$tool]}")
done
[[ ${#missing[@]} -eq 0 ]] && exit 0
mapfile -t missing < <(printf '%s\n' "${missing[@]}" | sort -u)

if [[ $(id -u) -eq 0 ]]; then
    sudo=()
elif sudo -n true 2>/dev/null; then
    sudo=(sudo -n)
else
    echo "install-test-tools: missing ${missing[*]}; run: sudo apt-get install -y ${missing[*]}" >&2
    exit 1
fi
echo "install-test-tools: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
for tool in "${!package[@]}"; do
    command -v "$tool" >/dev/null 2>&1 || { echo "install-test-tools: $tool still missing" >&2; exit 1; }
done

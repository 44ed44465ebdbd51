#!/usr/bin/env bash
# Runs the README's two Quick-start commands, exactly as the README writes them, as root in a fresh
# minimal Debian 12 root (debootstrap --variant=minbase bookworm) that holds a clean clone of HEAD.
# CI runs on a machine that already has the packages, so only this check sees a missing install
# step. It is slow (the first run downloads about 1 GB), so it stays out of .ci/run: run it before
# resolving anything that changes scripts/install-deps.sh, a CMakeLists.txt, a find_package or
# pkg_check_modules line, or the README's two commands.
#
#   sudo scripts/check-fresh-debian.sh [options] [REPO]
#     REPO              the git repository whose HEAD is checked (default: this one); uncommitted
#                       changes are not part of HEAD and are not checked
#     --work DIR        where the root, its cached base tarball and the logs live
#                       (default: $RELUME_FRESH_DIR or /var/tmp/relume-fresh-debian)
#     --mirror URL      Debian mirror (default: http://deb.debian.org/debian)
#     --no-cache        debootstrap anew and download every package again, keeping nothing
#     --keep            leave the root in place afterwards, for a look inside
#
# The base root is cached as a tarball after debootstrap, and the downloaded .deb files in
# WORK/apt-archives: both only save time, neither installs anything. The host's packages are never
# touched, except that debootstrap itself is installed when it is missing. /proc, /sys and /dev
# (with /dev/pts) are mounted into the root for apt and the tests, and unmounted on every exit,
# Ctrl-C included. Exit status: 0 when both commands exit 0, 1 when either fails, 2 for bad usage or a
# set-up failure.
set -euo pipefail

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }

work="${RELUME_FRESH_DIR:-/var/tmp/relume-fresh-debian}"
mirror="http://deb.debian.org/debian"
cache=1
keep=0
repo=""
while [ $# -gt 0 ]; do
  case "$1" in
    --work) work="$2"; shift 2 ;;
    --mirror) mirror="$2"; shift 2 ;;
    --no-cache) cache=0; shift ;;
    --keep) keep=1; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "check-fresh-debian: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    *) [ -z "$repo" ] || { echo "check-fresh-debian: more than one REPO given" >&2; exit 2; }
       repo="$1"; shift ;;
  esac
done
[ -n "$repo" ] || repo="$(cd "$(dirname "$0")/.." && pwd)"
repo="$(cd "$repo" && git rev-parse --show-toplevel)" ||
  { echo "check-fresh-debian: '$repo' is not a git repository" >&2; exit 2; }
if [ "$(id -u)" -ne 0 ]; then
  echo "check-fresh-debian: needs root (debootstrap, chroot and mount); run it with sudo" >&2
  exit 2
fi

say() { printf 'check-fresh-debian: %s\n' "$*" >&2; }

# The README's commands: the first two fenced `sh` blocks of its "Quick start" section, each one
# line, taken as they stand.
readme="$repo/README.md"
mapfile -t commands < <(awk '
  /^## / { in_qs = ($0 ~ /^## Quick start/) }
  in_qs && /^```sh[[:space:]]*$/ { in_block = 1; text = ""; next }
  in_block && /^```[[:space:]]*$/ { in_block = 0; print text; next }
  in_block { text = (text == "" ? $0 : text "\n" $0) }
' "$readme" | head -n 2)
if [ "${#commands[@]}" -ne 2 ] || [ -z "${commands[0]}" ] || [ -z "${commands[1]}" ]; then
  say "$readme: its Quick start section must hold two one-line \`\`\`sh blocks (found ${#commands[@]})"
  exit 2
fi

if ! command -v debootstrap >/dev/null 2>&1; then
  say "installing debootstrap on the host"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap >/dev/null ||
    { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap >/dev/null; }
fi

mkdir -p "$work/logs"
root="$work/root.$$"
base_tar="$work/base-bookworm-minbase.tar"
archives="$work/apt-archives"
mounted=()

mount_into_root() {  # SOURCE TARGET [mount args...]
  local target="$root$2"
  mkdir -p "$target"
  mount "${@:3}" "$1" "$target"
  mounted+=("$target")
}

# A recursive bind, made a slave so that nothing mounted or unmounted inside the root reaches the
# host's own tree.
bind_into_root() {  # HOST_DIR
  mount_into_root "$1" "$1" --rbind
  mount --make-rslave "$root$1"
}

cleanup() {
  local status=$?
  trap - EXIT INT TERM
  if [ -d "$root" ]; then
    # Processes left behind in the root (an Xvfb of a test, say) would keep its mounts busy.
    for p in /proc/[0-9]*; do
      if [ "$(readlink "$p/root" 2>/dev/null)" = "$root" ]; then kill -9 "${p#/proc/}" 2>/dev/null || true; fi
    done
    local i
    for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do
      umount -R "${mounted[i]}" 2>/dev/null || umount -R -l "${mounted[i]}" 2>/dev/null ||
        say "could not unmount ${mounted[i]}"
    done
    if grep -q " $root/" /proc/self/mounts; then
      say "something is still mounted under $root: it is left in place (unmount it, then delete it)"
    elif [ "$keep" -eq 1 ]; then
      say "the root is kept at $root"
    else
      rm -rf --one-file-system "$root"
    fi
  fi
  exit "$status"
}
trap cleanup EXIT
trap 'say "interrupted"; exit 130' INT TERM

t_setup=$(date +%s)
if [ "$cache" -eq 1 ] && [ -f "$base_tar" ]; then
  say "base root from the cached $base_tar"
  mkdir -p "$root"
  tar -xpf "$base_tar" -C "$root"
else
  say "debootstrap --variant=minbase bookworm (log: $work/logs/debootstrap.log)"
  if ! debootstrap --variant=minbase bookworm "$root" "$mirror" >"$work/logs/debootstrap.log" 2>&1; then
    say "debootstrap failed; the end of its log:"
    tail -n 20 "$work/logs/debootstrap.log" >&2
    exit 2
  fi
  if [ "$cache" -eq 1 ]; then tar -cpf "$base_tar" -C "$root" .; fi
fi
# The archive lists of a freshly installed Debian 12, not only debootstrap's single line.
cat >"$root/etc/apt/sources.list" <<EOF
deb $mirror bookworm main
deb $mirror bookworm-updates main
deb http://security.debian.org/debian-security bookworm-security main
EOF
cp /etc/resolv.conf "$root/etc/resolv.conf"
mount_into_root proc /proc -t proc
bind_into_root /sys
bind_into_root /dev
if [ "$cache" -eq 1 ]; then
  mkdir -p "$archives/partial"
  mount_into_root "$archives" /var/cache/apt/archives --bind
fi

head_commit="$(git -C "$repo" rev-parse HEAD)"
if [ -n "$(git -C "$repo" status --porcelain --untracked-files=no)" ]; then
  say "note: $repo has uncommitted changes; only HEAD ($head_commit) is checked"
fi
git clone -q --no-local "$repo" "$root/root/relume"
git -C "$root/root/relume" checkout -q "$head_commit"
say "set-up took $(($(date +%s) - t_setup)) s; checking $head_commit"

failed=0
results=()
for i in 0 1; do
  cmd="${commands[i]}"
  log="$work/logs/command-$((i + 1)).log"
  say "command $((i + 1)): $cmd (log: $log)"
  t0=$(date +%s)
  # In the background, so that a signal runs the trap at once rather than after the command.
  chroot "$root" /usr/bin/env -i HOME=/root TERM=dumb LANG=C.UTF-8 \
    PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    /bin/bash -c "cd /root/relume && $cmd" >"$log" 2>&1 &
  set +e
  wait $!
  rc=$?
  set -e
  dt=$(($(date +%s) - t0))
  results+=("command $((i + 1)): exit $rc in ${dt} s: $cmd")
  if [ "$rc" -ne 0 ]; then
    failed=1
    say "command $((i + 1)) failed (exit $rc); the end of its log:"
    tail -n 25 "$log" >&2
  else
    tail -n 3 "$log" >&2
  fi
done

echo "check-fresh-debian: $head_commit on a fresh Debian 12 (minbase) root:"
printf '  %s\n' "${results[@]}"
if [ "$failed" -ne 0 ]; then
  echo "check-fresh-debian: FAILED"
  exit 1
fi
echo "check-fresh-debian: both README commands passed"

#!/usr/bin/env bash
# A stand-in for ssh that runs the command on this machine the way a login on another host
# would: in $HOME, with a clean environment (HOME, PATH, USER, LANG and SHELL only), through
# `bash -c` on the arguments after the host joined by spaces, as sshd does. With it, GNU
# parallel's remote path (`-S` host lists, `--workdir`, its quoting of the command) runs with
# host names that all mean this machine, without an ssh server:
#   parallel --ssh tests/app/loopback_ssh.sh -S 1/hostA,1/hostB --workdir "$PWD" ...
# ssh options before the host are accepted and ignored. When LOOPBACK_SSH_LOG is set, each call
# appends the host name to that file (the scale-out test checks that every host got work).
while [ $# -gt 0 ]; do
  case $1 in
    -[BbcDEeFIiJLlmOopQRSWw]) shift 2 ;;  # options that take a value
    --) shift; break ;;
    -*) shift ;;
    *) break ;;
  esac
done
host=${1:?usage: loopback_ssh.sh [ssh options] HOST COMMAND...}
shift
[ "${1:-}" = "--" ] && shift
if [ -n "${LOOPBACK_SSH_LOG:-}" ]; then echo "$host" >>"$LOOPBACK_SSH_LOG"; fi
cd "${HOME:-/}" || exit 255
exec env -i HOME="${HOME:-/}" PATH="$PATH" USER="${USER:-$(id -un)}" LANG=C.UTF-8 \
  SHELL=/bin/bash /bin/bash -c "$*"

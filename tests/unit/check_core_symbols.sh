#!/bin/sh
# check_core_symbols.sh CORE_LIB IO_LIB: the daemon's pure core
# (libhexforce_daemon_core.a) calls no socket, file, libsystemd, libcrypto
# or LCM function, nor an lcm-gen encoder or decoder (daemon/io marshals);
# the I/O library around it does (the negative control: the same pattern
# must find them there, or the check proves nothing).
set -eu
core=$1 io=$2
# (fortified builds call __fprintf_chk, __read_chk ...: the same functions)
pattern='^(__)?(socket|bind|connect|send|sendto|sendmsg|sendmmsg|recv|recvfrom|recvmsg|recvmmsg|ioctl|poll|select|open|openat|fopen|fdopen|read|write|fsync|rename|sd_[a-z_]+|HMAC.*|EVP_.*|OPENSSL_.*|CRYPTO_.*|lcm_[a-z_]+|hexforce_[a-z_]+_t_[a-z_]+|clock_gettime|nanosleep|clock_nanosleep|fprintf|printf|puts|fputs|syslog)(_chk)?$'
undefined() { nm -u "$1" | awk 'NF >= 2 { print $2 }' | sort -u; }
bad=$(undefined "$core" | grep -E "$pattern" || true)
if [ -n "$bad" ]; then
  echo "FAIL: the daemon's core calls I/O: $(echo $bad)"
  exit 1
fi
control=$(undefined "$io" | grep -E "$pattern" || true)
if [ -z "$control" ]; then
  echo "FAIL: the pattern finds no I/O call in the I/O library either: the check is blind"
  exit 1
fi
echo "ok: the core calls no I/O; the I/O library calls $(echo $control | wc -w) such functions ($(echo $control | cut -c1-120)...)"

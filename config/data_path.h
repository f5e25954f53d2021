/*
 * data_path.h: where a command finds the project's data (the robot
 * configurations of config/): the install's, relative to the binary itself
 * (<prefix>/share/hexforce/config beside <prefix>/bin), where that folder
 * exists, so that a .deb, a --prefix install and a DESTDIR staging each
 * find their own and never the build machine's; else, for a binary run
 * from the build tree it was built in, the source tree's.
 */
#ifndef HEXFORCE_CONFIG_DATA_PATH_H
#define HEXFORCE_CONFIG_DATA_PATH_H

#include <stddef.h>

/* The folder of the robot configurations (no trailing slash), for the
 * running binary, unless the environment's HEXFORCE_CONFIG_DIR names
 * another. Never NULL: if the binary's own path cannot be read, the
 * install's compiled-in folder. */
const char *DP_ConfigDir(void);

/* Which of the two: the folder for a binary at `exe` (an absolute path),
 * into out (len bytes). Returns 0, or -1 if it does not fit. */
int DP_ConfigDirFor(const char *exe, char *out, size_t len);

/* The daemon's configuration as an installed command finds it: for a
 * command in ROOT/usr/bin (or sbin), ROOT/etc/hexforce/hexforced.yaml; in
 * P/bin, P/etc/hexforce/hexforced.yaml (as the install puts it), into out
 * (len bytes). Returns 0, or -1 for a command that is not installed (the
 * build tree's, whose tests mean the source tree's models) or a path that
 * does not fit. The file itself may not exist. */
int DP_DaemonConfigFor(const char *exe, char *out, size_t len);

/* The same for the running binary; NULL when it is not installed. Where
 * the binary's own path cannot be read (no /proc), the path the install
 * puts it at (CMake's sysconfdir). */
const char *DP_DaemonConfig(void);

#endif

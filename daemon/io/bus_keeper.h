/*
 * bus_keeper.h: the thread that keeps the CAN buses open. Every period it
 * asks each bus whose interface went down, or was recreated, whether it is
 * back (if_nametoindex, socket, ioctl: system calls the loop thread must
 * not make) and parks a new socket for the loop to take at its next wake
 * (MIO_Prepare / MIO_Adopt). It logs nothing: the loop reports the
 * reopens, the status the buses that are down.
 */
#ifndef HEXFORCE_DAEMON_BUS_KEEPER_H
#define HEXFORCE_DAEMON_BUS_KEEPER_H

#include <stddef.h>

#include "daemon/io/motor_io.h"

typedef struct bkp bkp;

/* Starts the keeper of io's buses, checking every period_s (> 0) seconds.
 * A dry run needs none: returns a keeper that does nothing. Returns NULL
 * with the reason in err. */
bkp *BKP_Start(mio *io, double period_s, char *err, size_t err_len);

/* Stops and joins it. Returns 0, or -1 if it did not stop within 2 s (stuck
 * in a system call): it is left behind, still using io, which the caller
 * must then not close; the process exits without it. NULL is allowed. */
int BKP_Stop(bkp *k);

#endif

/*
 * physics_server.h: hexforce-sim --serve-world: MuJoCo worlds for clients at
 * the far end of a world link (physics_link.h), one session after another,
 * on one stream or on the connections to a listening Unix socket.
 */
#ifndef HEXFORCE_SIM_REPLAY_WORLD_SERVER_H
#define HEXFORCE_SIM_REPLAY_WORLD_SERVER_H

#include <signal.h>
#include <stddef.h>

/* Listens on the Unix socket `path` (made afresh). Returns the fd, or
 * -errno with the reason in err. */
int WS_Listen(const char *path, char *err, size_t err_len);

/* Serves the stream fd until it ends (or *stop is set): each CREATE
 * builds a world afresh, each PLACE and STEP is answered with its
 * snapshot, anything else with an ERROR; progress and errors go to
 * stderr. Returns the count of sessions served, or -1 if the stream
 * failed (not merely ended). */
long WS_ServeStream(int fd, volatile sig_atomic_t *stop);

/* Accepts connections on the listening fd one after another and serves
 * each until it ends, until *stop is set. Returns 0, or -1 if accept
 * failed. */
int WS_ServeListener(int listen_fd, volatile sig_atomic_t *stop);

#endif

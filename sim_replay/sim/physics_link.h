/*
 * physics_link.h: hexforce-sim's physics over a byte stream. The MuJoCo
 * world runs where the CPU is fast (hexforce-sim --serve-world, on the
 * host of tests/vm), and the rest of the simulator (the drives on the bus,
 * the planner, the metrics) where the daemon and its buses are (the
 * guest): the stream is a virtio-serial port there, or a Unix socket.
 *
 * A message is a header (magic, type, payload length; native byte order:
 * both ends are the same build on the same machine, which the CREATE
 * message checks) and the payload. One world a session: CREATE (the
 * model's MJCF) starts one, then PLACE and STEP, each answered by a
 * SNAPSHOT of everything the world reports, or by ERROR (a text); both
 * carry the session, and a client passes over another's. A reader that
 * meets bytes that are not a header skips to the next magic. A client
 * killed in the middle of its own message, on a stream its successor
 * shares (a virtio-serial port), can take the successor's first request
 * with it: the successor then fails, naming the link (no answer), and the
 * one after it starts clean.
 */
#ifndef HEXFORCE_SIM_REPLAY_WORLD_LINK_H
#define HEXFORCE_SIM_REPLAY_WORLD_LINK_H

#include <stddef.h>
#include <stdint.h>
#include <sys/un.h>

#include "control/robot.h"

enum {
  WL_CREATE = 1,     /* wl_hello, then the MJCF text */
  WL_PLACE = 2,      /* wl_place */
  WL_STEP = 3,       /* wl_step */
  WL_SNAPSHOT = 4,   /* wl_snapshot */
  WL_ERROR = 5,      /* the session it answers (uint64_t), then a text */
};

#define WL_MAGIC 0x4c574648u           /* "HFWL" */
#define WL_MAX_PAYLOAD (1u << 17)      /* the MJCF of sim_model.c fits in 64 KiB */
#define WL_VERSION 1u

typedef struct {
  uint32_t version;         /* WL_VERSION */
  uint32_t snapshot_size;   /* sizeof(wl_snapshot): the same build at both ends */
  uint64_t session;         /* the client's own number, echoed in every snapshot */
} wl_hello;

typedef struct {
  double pos[3];
  double heading;
  double q[HF_LEGS][HF_JOINTS];
} wl_place;

typedef struct {
  double tau[HF_LEGS][HF_JOINTS];
  double push[3];           /* on the body at its centre of mass, world, N */
} wl_step;

/* What mujoco_world.h reports, after a PLACE or a STEP. The session is the
 * last CREATE's: a client discards snapshots of another (a virtio-serial
 * port outlives its clients, so an answer to one killed mid-request can
 * wait there for the next). */
typedef struct {
  uint64_t session;
  double time, timestep;
  double q[HF_LEGS][HF_JOINTS], qd[HF_LEGS][HF_JOINTS];
  double pos[3], quat[4], vel[3], omega[3];
  double feet[HF_LEGS][3], force[HF_LEGS][3], slip[HF_LEGS][3];
  int32_t touches;
  char what[160];
} wl_snapshot;

/* A stream Unix socket for `path` (not yet connected or bound), its
 * address in *a. Returns the fd, or -errno with the reason, naming the
 * path, in err. */
int WL_UnixSocket(const char *path, struct sockaddr_un *a, char *err, size_t err_len);

/* Opens the stream at `path`: a Unix socket (connected to) or a device
 * such as a virtio-serial port (opened read-write). Returns the fd, or
 * -errno with the reason, naming the path, in err. */
int WL_Open(const char *path, char *err, size_t err_len);

/* Writes one message, all of it. Returns 0, or -errno. */
int WL_Send(int fd, uint32_t type, const void *payload, size_t len);

/* Reads the next message into buf (up to cap bytes of payload): its type
 * in *type and payload length in *len. Waits at most timeout_ms for each
 * part (negative: no limit). Returns 0; -EPIPE at the end of the stream;
 * -ETIMEDOUT; -EMSGSIZE for a payload over cap (skipped); or -errno. */
int WL_Receive(int fd, uint32_t *type, void *buf, size_t cap, size_t *len, int timeout_ms);

#endif

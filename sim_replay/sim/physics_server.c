/*
 * physics_server.c: MuJoCo worlds served over a world link (see
 * physics_server.h).
 */
#define _GNU_SOURCE
#include "sim_replay/sim/physics_server.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "sim_replay/sim/mujoco_world.h"
#include "sim_replay/sim/physics_link.h"

/* how often a wait for the next request looks at *stop, and how long a
 * message begun may take to arrive whole */
#define WS_POLL_MS 500
#define WS_MESSAGE_MS 30000

int WS_Listen(const char *path, char *err, size_t err_len)
{
  struct sockaddr_un a;
  const int fd = WL_UnixSocket(path, &a, err, err_len);
  if (fd < 0)
    return fd;
  struct stat st;
  if (lstat(path, &st) == 0 && !S_ISSOCK(st.st_mode)) {   /* never a file that is not a socket */
    close(fd);
    snprintf(err, err_len, "%s: exists and is not a socket", path);
    return -EEXIST;
  }
  if (unlink(path) != 0 && errno != ENOENT) {
    const int e = errno;
    close(fd);
    snprintf(err, err_len, "%s: cannot remove the old socket: %s", path, strerror(e));
    return -e;
  }
  if (bind(fd, (const struct sockaddr *)&a, sizeof a) != 0 || listen(fd, 4) != 0) {
    const int e = errno;
    close(fd);
    snprintf(err, err_len, "%s: %s", path, strerror(e));
    return -e;
  }
  return fd;
}

/* An ERROR: the session it answers (its client passes over others'), then
 * the text. */
static int answer_error(int fd, uint64_t session, const char *what)
{
  fprintf(stderr, "hexforce-sim: world: %s\n", what);
  char msg[sizeof session + 512];
  const size_t n = strlen(what) < 512 ? strlen(what) : 512;
  memcpy(msg, &session, sizeof session);
  memcpy(msg + sizeof session, what, n);
  return WL_Send(fd, WL_ERROR, msg, sizeof session + n);
}

static int answer_snapshot(int fd, const mujoco_world *w, uint64_t session)
{
  wl_snapshot snap;
  SW_Snapshot(w, &snap);
  snap.session = session;
  return WL_Send(fd, WL_SNAPSHOT, &snap, sizeof snap);
}

/* A CREATE: the world built afresh from its MJCF (*w replaced). */
static int create(int fd, mujoco_world **w, uint64_t *session, char *msg, size_t len)
{
  char why[1024];
  wl_hello hello;
  if (len < sizeof hello + 1 || msg[len - 1] != '\0')
    return answer_error(fd, len >= sizeof hello ? ((const wl_hello *)(const void *)msg)->session : 0,
                        "CREATE: not a hello and a NUL-terminated MJCF");
  memcpy(&hello, msg, sizeof hello);
  if (hello.version != WL_VERSION || hello.snapshot_size != sizeof(wl_snapshot)) {
    snprintf(why, sizeof why, "CREATE: version %u with %u-byte snapshots, where this build has %u and %zu: "
             "both ends must be the same build", hello.version, hello.snapshot_size, WL_VERSION,
             sizeof(wl_snapshot));
    return answer_error(fd, hello.session, why);
  }
  SW_Destroy(*w);
  *w = SW_CreateFromXML(msg + sizeof hello, why, sizeof why);
  if (!*w)
    return answer_error(fd, hello.session, why);
  *session = hello.session;
  return answer_snapshot(fd, *w, *session);
}

/* One request: 0 (answered), or -errno of the stream. */
static int serve_one(int fd, mujoco_world **w, uint64_t *session, uint32_t type, char *msg, size_t len,
                     long *sessions)
{
  if (type == WL_CREATE) {
    ++*sessions;
    return create(fd, w, session, msg, len);
  }
  if (type != WL_PLACE && type != WL_STEP) {
    char why[64];
    snprintf(why, sizeof why, "a message of type %u: not a request", type);
    return answer_error(fd, *session, why);
  }
  if (!*w)
    return answer_error(fd, *session, "PLACE or STEP before a CREATE: no world");
  if (type == WL_PLACE) {
    wl_place pl;
    if (len != sizeof pl)
      return answer_error(fd, *session, "PLACE: wrong size");
    memcpy(&pl, msg, sizeof pl);
    SW_Place(*w, pl.pos, pl.heading, (const double(*)[HF_JOINTS])pl.q);
  } else {
    wl_step st;
    if (len != sizeof st)
      return answer_error(fd, *session, "STEP: wrong size");
    memcpy(&st, msg, sizeof st);
    SW_Push(*w, st.push);
    SW_Step(*w, (const double(*)[HF_JOINTS])st.tau);
  }
  return answer_snapshot(fd, *w, *session);
}

long WS_ServeStream(int fd, volatile sig_atomic_t *stop)
{
  static char msg[WL_MAX_PAYLOAD];
  mujoco_world *w = NULL;
  uint64_t session = 0;
  long sessions = 0;
  int failed = 0;
  while (!*stop) {
    /* a short wait for a message to begin (to see *stop), then a long one
     * for the whole of it: the guest of tests/vm stalls now and then */
    struct pollfd pf = {.fd = fd, .events = POLLIN};
    const int ready = poll(&pf, 1, WS_POLL_MS);
    if (ready == 0 || (ready < 0 && errno == EINTR))
      continue;
    uint32_t type = 0;
    size_t len = 0;
    const int r = ready < 0 ? -errno : WL_Receive(fd, &type, msg, sizeof msg, &len, WS_MESSAGE_MS);
    if (r == -EPIPE)
      break;
    if (r == -EMSGSIZE) {   /* skipped, unanswered: no client asked it (or the stream tore) */
      fprintf(stderr, "hexforce-sim: world: a message of %zu bytes skipped\n", len);
      continue;
    }
    if (r != 0 || serve_one(fd, &w, &session, type, msg, len, &sessions) != 0) {
      fprintf(stderr, "hexforce-sim: world: the stream: %s\n", strerror(r ? -r : errno));
      failed = 1;
      break;
    }
  }
  SW_Destroy(w);
  return failed ? -1 : sessions;
}

int WS_ServeListener(int listen_fd, volatile sig_atomic_t *stop)
{
  while (!*stop) {
    struct pollfd pf = {.fd = listen_fd, .events = POLLIN};
    const int ready = poll(&pf, 1, WS_POLL_MS);
    if (ready < 0 && errno == EINTR)
      continue;
    if (ready < 0) {
      fprintf(stderr, "hexforce-sim: world: poll: %s\n", strerror(errno));
      return -1;
    }
    if (ready == 0)
      continue;
    const int fd = accept4(listen_fd, NULL, NULL, SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR || errno == ECONNABORTED)
        continue;
      fprintf(stderr, "hexforce-sim: world: accept: %s\n", strerror(errno));
      return -1;
    }
    const long n = WS_ServeStream(fd, stop);
    fprintf(stderr, "hexforce-sim: world: a client served (%ld world%s)\n", n, n == 1 ? "" : "s");
    close(fd);
  }
  return 0;
}

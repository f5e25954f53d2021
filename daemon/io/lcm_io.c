/* lcm_io.c: LCM in and out for hexforced. */
#include "daemon/io/lcm_io.h"

#include <lcm/lcm.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>

#define LIO_BUF (64 * 1024)

struct lio {
  lcm_t *lcm;
  lio_handlers handlers;
  void *user;
  unsigned long publish_errors;
  unsigned char buf[LIO_BUF];
};

static void on_body_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
  (void)channel;
  lio *l = user;
  l->handlers.body_state(l->user, rbuf->data, (int)rbuf->data_size);
}

static void on_command(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
  (void)channel;
  lio *l = user;
  l->handlers.command(l->user, rbuf->data, (int)rbuf->data_size);
}

lio *LIO_Open(const char *url, const lio_handlers *handlers, void *user, char *err, size_t err_len)
{
  lio *l = calloc(1, sizeof *l);
  if (!l) {
    snprintf(err, err_len, "out of memory");
    return NULL;
  }
  if (handlers)
    l->handlers = *handlers;
  l->user = user;
  l->lcm = lcm_create(url);
  if (!l->lcm) {
    snprintf(err, err_len, "LCM: cannot open '%s' (for udpm: is there a multicast route? "
                           "ip route add 224.0.0.0/4 dev lo)", url);
    free(l);
    return NULL;
  }
  if (handlers && (!lcm_subscribe(l->lcm, LIO_CH_BODY_STATE, on_body_state, l) ||
                   !lcm_subscribe(l->lcm, LIO_CH_COMMAND, on_command, l))) {
    snprintf(err, err_len, "LCM: cannot subscribe on '%s'", url);
    LIO_Close(l);
    return NULL;
  }
  return l;
}

void LIO_Close(lio *l)
{
  if (!l)
    return;
  if (l->lcm)
    lcm_destroy(l->lcm);
  free(l);
}

int LIO_Drain(lio *l, int max)
{
  const int fd = lcm_get_fileno(l->lcm);
  int n = 0;
  while (n < max) {
    struct pollfd p = {fd, POLLIN, 0};
    const int r = poll(&p, 1, 0);
    if (r <= 0 || !(p.revents & POLLIN))
      break;
    if (lcm_handle(l->lcm) != 0)
      return -1;
    n++;
  }
  return n;
}

#define PUBLISH(fn, type, channel)                                                     \
  int fn(lio *l, const type *msg)                                                      \
  {                                                                                    \
    const int n = type##_encode(l->buf, 0, (int)sizeof l->buf, msg);                   \
    if (n < 0 || lcm_publish(l->lcm, channel, l->buf, (unsigned)n) != 0) {             \
      l->publish_errors++;                                                             \
      return -1;                                                                       \
    }                                                                                  \
    return 0;                                                                          \
  }

PUBLISH(LIO_PublishJointCommand, hexforce_joint_command_t, LIO_CH_JOINT_COMMAND)
PUBLISH(LIO_PublishForces, hexforce_force_distribution_t, LIO_CH_FORCES)

int LIO_PublishRaw(lio *l, const char *channel, const void *data, int len)
{
  if (len < 0 || lcm_publish(l->lcm, channel, data, (unsigned)len) != 0) {
    l->publish_errors++;
    return -1;
  }
  return 0;
}

int LIO_Fd(const lio *l)
{
  return l->lcm ? lcm_get_fileno(l->lcm) : -1;
}

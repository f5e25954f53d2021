/* drive_side.c: the emulated drives served on their buses (drive_side.h). */
#define _GNU_SOURCE   /* ppoll */
#include "sim_replay/world/drive_side.h"

#include <poll.h>
#include <string.h>
#include <time.h>

#include "cli/clock.h"

void DSD_Init(drive_side *d, drive_buses *buses, demu *drives, int answer, const dsd_hooks *hooks)
{
  memset(d, 0, sizeof *d);
  d->buses = buses;
  d->drives = drives;
  d->answer = answer;
  if (hooks)
    d->hooks = *hooks;
}

/* n answers onto bus b; those the kernel took to the caller. */
static void send_answers(drive_side *d, int b, const hf_can_frame *out, int n)
{
  if (n <= 0)
    return;
  cant_bus *bus = d->buses->bus[b];
  const uint64_t before = CANT_Stats(bus)->tx_frames;
  const int64_t stamp = CLK_RealNs();
  (void)CANT_Send(bus, out, n);   /* a refused one drops the rest, counted in the stats */
  const int sent = (int)(CANT_Stats(bus)->tx_frames - before);
  d->answers_sent += sent;
  if (sent > 0 && d->hooks.on_sent)
    d->hooks.on_sent(d->hooks.ctx, b, out, sent, stamp);
}

/* What bus b has: heard, and answered as the drives would. A late read
 * brings many cycles at once: the answers go out whenever the next frame's
 * might not fit, so that every SYNC gets every drive's PDOs. */
static void serve_bus(drive_side *d, int b)
{
  hf_can_frame in[CANT_MAX_BATCH], out[CANT_MAX_BATCH];
  cant_rx_meta meta[CANT_MAX_BATCH];
  const int got = CANT_Receive(d->buses->bus[b], in, meta, CANT_MAX_BATCH);
  const int most = d->answer ? DEMU_MaxAnswers(d->drives, b) : 0;
  int nout = 0;
  for (int f = 0; f < got; f++) {
    if (d->hooks.on_heard)
      d->hooks.on_heard(d->hooks.ctx, b, &in[f], &meta[f]);
    if (!d->answer || meta[f].late)   /* a drive hears its bus in order: a late frame is not handed to it */
      continue;
    if (CANT_MAX_BATCH - nout < most) {
      send_answers(d, b, out, nout);
      nout = 0;
    }
    nout += DEMU_Receive(d->drives, b, &in[f], &out[nout], CANT_MAX_BATCH - nout);
    if (d->hooks.on_answered)
      d->hooks.on_answered(d->hooks.ctx, b);
  }
  send_answers(d, b, out, nout);
}

unsigned DSD_Wait(drive_side *d, const int *fds, int nfd, double wait_s)
{
  struct pollfd pf[JM_MAX_BUSES + 8];
  int who[JM_MAX_BUSES + 8], np = 0;
  for (int b = 0; d->buses && b < d->buses->map->nbus; b++) {
    if (CANT_Stats(d->buses->bus[b])->down)
      continue;   /* left to DSD_Maintain */
    who[np] = b;
    pf[np++] = (struct pollfd){CANT_Fd(d->buses->bus[b]), POLLIN, 0};
  }
  for (int i = 0; i < nfd && i < 8; i++) {
    who[np] = -1 - i;
    pf[np++] = (struct pollfd){fds[i], POLLIN, 0};
  }
  if (!(wait_s > 0))
    wait_s = 0;
  const struct timespec ts = {(time_t)wait_s, (long)((wait_s - (double)(time_t)wait_s) * 1e9)};
  ppoll(pf, (nfds_t)np, &ts, NULL);
  unsigned ready = 0;
  for (int i = 0; i < np; i++) {
    /* POLLERR too: an interface that went down leaves an error on the
     * socket that only a read clears */
    if (!(pf[i].revents & (POLLIN | POLLERR | POLLHUP)))
      continue;
    if (who[i] >= 0)
      serve_bus(d, who[i]);
    else
      ready |= 1u << (-1 - who[i]);
  }
  return ready;
}

void DSD_Maintain(drive_side *d, double now)
{
  if (!d->buses || now < d->next_maintenance)
    return;
  d->next_maintenance = now + 0.1;
  BUS_Maintain(d->buses, now);
  if (!d->answer)
    return;
  for (int b = 0; b < d->buses->map->nbus; b++) {
    hf_can_frame hb[JM_MOTORS];
    send_answers(d, b, hb, DEMU_Heartbeats(d->drives, b, hb, JM_MOTORS));
  }
}

int DSD_Drain(drive_side *d, int b)
{
  if (!d->buses || CANT_Stats(d->buses->bus[b])->down)
    return 0;
  hf_can_frame in[CANT_MAX_BATCH];
  cant_rx_meta meta[CANT_MAX_BATCH];
  const int got = CANT_Receive(d->buses->bus[b], in, meta, CANT_MAX_BATCH);
  for (int f = 0; f < got && d->hooks.on_heard; f++)
    d->hooks.on_heard(d->hooks.ctx, b, &in[f], &meta[f]);
  return got;
}

/*
 * hexforce-bench-can: one control cycle's CAN output for 18 MIT motors on 6
 * buses (socketpairs standing in for interfaces), encode + send, syscalls
 * included; median and p99 of 10,000 cycles. Baselines in the same run:
 * the encoding alone, and the same frames sent one write() per frame (what
 * batching with sendmmsg saves).
 */
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>
#include <linux/can.h>

#include "cli/cli.h"
#include "drivers/can_transport.h"
#include "drivers/motor.h"
#include "bench_util.h"

#define CYCLES 10000
#define BUSES 6
#define PER_BUS 3

static void report(const char *name, long long *ns, int n)
{
  qsort(ns, (size_t)n, sizeof *ns, cmp_ll);
  printf("%-36s median %7lld ns   p99 %7lld ns\n", name, ns[n / 2], ns[(int)(0.99 * (n - 1))]);
}

static void drain(int fd)
{
  char buf[64];
  while (read(fd, buf, sizeof buf) > 0) {}
}

static void usage(FILE *f) { fputs("usage: hexforce-bench-can (no options: 10,000 cycles, socketpairs)\n", f); }

int main(int argc, char **argv)
{
  static const cli_spec spec = {.program = "hexforce-bench-can", .version = HEXFORCE_VERSION, .usage = usage};
  const int first = CLI_Parse(&spec, argc, argv, NULL);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (first < argc) return CLI_Fail(&spec, "unexpected argument '%s' (it takes no options)", argv[first]);
  int pairs[BUSES][2];
  cant_bus *bus[BUSES];
  motor_config cfg[BUSES * PER_BUS];
  motor_state st[BUSES * PER_BUS];
  char err[128];
  for (int b = 0; b < BUSES; b++) {
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, pairs[b]) != 0) {
      perror("hexforce-bench-can: socketpair");
      return 1;
    }
    bus[b] = CANT_OpenFd(pairs[b][0], "pair", NULL, err, sizeof err);
    if (!bus[b]) {
      fprintf(stderr, "hexforce-bench-can: %s\n", err);
      return 1;
    }
  }
  for (int i = 0; i < BUSES * PER_BUS; i++) {
    cfg[i] = (motor_config){.node_id = (uint32_t)(i % PER_BUS + 1), .mit = MOT_AK80_9};
    MOT_InitState(&st[i]);
  }
  static long long t_cycle[CYCLES], t_encode[CYCLES], t_naive[CYCLES];
  hf_can_frame out[BUSES][PER_BUS];
  for (int c = 0; c < CYCLES; c++) {
    const motor_setpoint sp = {0.001 * c, 0.1, 20.0, 0.5, 1.5};
    /* encode + send, batched per bus */
    long long t0 = CLK_MonoNs();
    for (int b = 0; b < BUSES; b++) {
      for (int k = 0; k < PER_BUS; k++)
        MOT_DRIVER_MIT.encode(&cfg[b * PER_BUS + k], &st[b * PER_BUS + k], &sp, &out[b][k], 1, NULL);
      CANT_Send(bus[b], out[b], PER_BUS);
    }
    long long t1 = CLK_MonoNs();
    t_cycle[c] = t1 - t0;
    for (int b = 0; b < BUSES; b++)
      drain(pairs[b][1]);
    /* baseline: encoding alone */
    t0 = CLK_MonoNs();
    for (int b = 0; b < BUSES; b++)
      for (int k = 0; k < PER_BUS; k++)
        MOT_DRIVER_MIT.encode(&cfg[b * PER_BUS + k], &st[b * PER_BUS + k], &sp, &out[b][k], 1, NULL);
    t1 = CLK_MonoNs();
    t_encode[c] = t1 - t0;
    /* baseline: one write() per frame */
    t0 = CLK_MonoNs();
    for (int b = 0; b < BUSES; b++)
      for (int k = 0; k < PER_BUS; k++) {
        struct can_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = out[b][k].id;
        f.len = 8;
        memcpy(f.data, out[b][k].data, 8);
        if (write(pairs[b][0], &f, sizeof f) != (ssize_t)sizeof f)
          return 1;
      }
    t1 = CLK_MonoNs();
    t_naive[c] = t1 - t0;
    for (int b = 0; b < BUSES; b++)
      drain(pairs[b][1]);
  }
  for (int b = 0; b < BUSES; b++)
    if (CANT_Stats(bus[b])->tx_frames != (uint64_t)CYCLES * PER_BUS) {
      fprintf(stderr, "hexforce-bench-can: bus %d sent %llu frames, expected %d\n", b,
              (unsigned long long)CANT_Stats(bus[b])->tx_frames, CYCLES * PER_BUS);
      return 1;
    }
  printf("hexforce-bench-can: 18 MIT motors on 6 socketpair buses, %d cycles\n", CYCLES);
  report("encode + send (sendmmsg per bus)", t_cycle, CYCLES);
  report("baseline: encode only", t_encode, CYCLES);
  report("baseline: one write() per frame", t_naive, CYCLES);
  for (int b = 0; b < BUSES; b++) {
    CANT_Close(bus[b]);
    close(pairs[b][1]);
  }
  return 0;
}

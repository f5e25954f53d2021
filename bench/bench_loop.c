/*
 * bench_loop.c: hexforce-bench-loop, the daemon's tick and its wake-ups.
 *
 * 1. The tick's CPU time by stage, over the paper's crawl (tripods and
 *    double support, reduced and QP) through the daemon's own modules on six
 *    AF_UNIX buses whose far ends answer like MIT drives (between ticks,
 *    untimed): receive (body state decoded and checked), solve (IK +
 *    force distribution), encode (faults, safety, setpoints, limits,
 *    frames), send (frames handed to the kernel); the total is "state
 *    decoded to frames handed to the kernel". Reading the replies, which the
 *    loop does between ticks, and IK alone (for scale) are timed beside.
 * 2. Wake-up at --rate: a bare clock_nanosleep loop and the daemon's loop
 *    (its LCM thread's handoff taken, then the tick, on the same CPU and
 *    priority), in alternating slices of the same run, so that the
 *    machine's drift falls on both alike: wake latency (woken after the
 *    scheduled time) and wake to send (the scheduled time to the frames
 *    handed to the kernel), median, p99, p99.9 and max; missed ticks
 *    (wake-ups later than one period). --load adds a background on other
 *    threads at normal priority: a CPU hog, and 10 kHz of body states over
 *    loopback LCM into the daemon's own LCM thread.
 *
 * Part 1 ticks through two bus paths alternately: the daemon's (one
 * sendmmsg for every bus, out of one socket whose messages name their
 * bus, as its raw CAN socket bound to every interface does) and the
 * baseline (a sendmmsg per bus on its own socket, the daemon before issue
 * 16). AF_UNIX sockets of this process stand in for the CAN interfaces.
 *
 * Prints median and p99 of every figure, and the verdicts against the
 * targets of issues 4 and 16 (tick median <= 10 us, p99 <= 30 us; tick
 * median <= 4 us; wake to send p99 <= the bare wake p99 + 30 us; wake p99
 * <= 1.2 x the bare loop's; no missed tick beyond the bare loop's).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <stddef.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/robot_config.h"
#include "daemon/core/command_gate.h"
#include "daemon/core/controller.h"
#include "daemon/io/helper_thread.h"
#include "daemon/io/lcm_io.h"
#include "daemon/io/lcm_marshal.h"
#include "daemon/io/input_threads.h"
#include "daemon/core/loop_stats.h"
#include "daemon/io/motor_io.h"
#include "hexforce_body_state_t.h"
#include "sim_replay/world/drive_emu.h"
#include "sim_replay/world/paper_crawl.h"

static int cmp_double(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

static double quantile(double *x, int n, double q)
{
  qsort(x, (size_t)n, sizeof *x, cmp_double);
  int k = (int)ceil(q * n) - 1;
  return x[k < 0 ? 0 : k >= n ? n - 1 : k];
}

static controller *ctl;
static ctl_output out;
static hf_robot robot;
static jm_map map;
static pc_scenario scenario;

/* Two ways to the same far ends, ticked alternately in one run: each bus
 * its own sendmmsg on its own socket (the daemon before issue 16, the
 * baseline), and one sendmmsg for every bus out of one socket whose
 * messages each name their bus (the daemon's way on CAN: a raw socket
 * bound to every interface). */
typedef struct {
  mio *io;
  int peer[JM_MAX_BUSES];      /* the drives' ends */
} bus_path;
static bus_path per_bus, shared;

/* The crawl's body state at t (the body at the origin, feet as the crawl
 * gives them in the body frame). */
static void crawl_state(double t, int64_t seq, hexforce_body_state_t *m)
{
  pc_state st;
  PC_State(&scenario, &robot, t, &st);
  memset(m, 0, sizeof *m);
  m->seq = seq;
  m->orientation[0] = 1.0;
  for (int j = 0; j < HF_LEGS; j++) {
    memcpy(m->feet[j], st.problem.feet[j], sizeof m->feet[j]);
    m->mode[j] = (int8_t)st.problem.mode[j];
  }
  m->delta = st.problem.delta;
  memcpy(m->load, st.problem.load, sizeof m->load);
}

/* The drives (sim_replay's emulation): a reply per command frame received.
 * Run between ticks, untimed, in part 1. (A thread on the other core would
 * be closer to real drives, but on AF_UNIX every send then wakes it, which
 * real CAN does not, and the send figure would carry that cost.) The peer
 * carries struct can_frame: id (4 bytes, host order), length, 3 pad, data. */
static demu drives;

static void answer(const bus_path *p)
{
  for (int b = 0; b < map.nbus; b++) {
    unsigned char rec[16];
    while (read(p->peer[b], rec, sizeof rec) == (ssize_t)sizeof rec) {
      hf_can_frame in, ans[4];
      memcpy(&in.id, rec, 4);
      in.len = rec[4] > 8 ? 8 : rec[4];
      memcpy(in.data, &rec[8], 8);
      const int n = DEMU_Receive(&drives, b, &in, ans, 4);
      for (int k = 0; k < n; k++) {
        unsigned char rep[16] = {0};
        memcpy(rep, &ans[k].id, 4);
        rep[4] = ans[k].len;
        memcpy(&rep[8], ans[k].data, 8);
        if (write(p->peer[b], rep, sizeof rep) != (ssize_t)sizeof rep)
          return;
      }
    }
  }
}

/* Part 2: the far ends swallow the frames (no replies: the bench's
 * controller does not check motor liveness), so that the loaded loop does
 * the daemon's own work and nothing else. */
static void swallow(const bus_path *p)
{
  for (int b = 0; b < map.nbus; b++) {
    unsigned char rec[16 * 32];
    while (read(p->peer[b], rec, sizeof rec) > 0) {
    }
  }
}

typedef struct {
  double replies, decode, solve, encode, send, total, ik;
  int64_t sent_ns;             /* CLOCK_MONOTONIC when the frames were handed over */
} tick_times;

static uint8_t packet[1024];

/* One tick of the daemon at crawl time t; stage times in ns. */
static void one_tick(const bus_path *path, double t, int64_t seq, double now, tick_times *tt, int replies)
{
  mio *io = path->io;
  hexforce_body_state_t m;
  crawl_state(t, seq, &m);
  const int n = hexforce_body_state_t_encode(packet, 0, sizeof packet, &m);
  ctl_bus_health health[JM_MAX_BUSES];
  /* between ticks: the replies of the last one */
  const int64_t r0 = CLK_MonoNs();
  MIO_Receive(io, ctl, now);
  MIO_Health(io, health);
  /* the tick: state decoded ... frames handed to the kernel */
  const int64_t t0 = CLK_MonoNs();
  LMS_BodyState(ctl, packet, n, now);
  const int64_t t1 = CLK_MonoNs();
  CTL_Tick(ctl, now, health, &out);
  const int64_t t2 = CLK_MonoNs();
  MIO_Send(io, &out);
  const int64_t t3 = CLK_MonoNs();
  if (tt) {
    tt->sent_ns = t3;
    tt->replies = (double)(t0 - r0);
    tt->decode = (double)(t1 - t0);
    tt->solve = (double)CTL_StageNs(ctl, CTL_STAGE_SOLVE);
    tt->encode = (double)(t2 - t1) - tt->solve;
    tt->send = (double)(t3 - t2);
    tt->total = (double)(t3 - t0);
    double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
    kin_status ks[HF_LEGS];
    int bad[HF_LEGS];
    fd_problem p;
    body_verdict v;
    body_msg bm;
    if (LMS_DecodeBody(packet, n, &bm) != 0 || BODY_Convert(&bm, 0, 0, 1e-3, &p, &v) != BODY_OK)
      memset(&p, 0, sizeof p);   /* not reached: the crawl's states decode */
    const int64_t k0 = CLK_MonoNs();
    KIN_InverseAll(&robot, (const double(*)[3])p.feet, q, jac, ks, bad);
    tt->ik = (double)(CLK_MonoNs() - k0);
  }
  if (replies)
    answer(path);
  else
    swallow(path);
}

/* An abstract AF_UNIX datagram address: "hexforce-bench-<pid>-<what><b>". */
static socklen_t bench_address(struct sockaddr_un *a, const char *what, int b)
{
  memset(a, 0, sizeof *a);
  a->sun_family = AF_UNIX;
  const int n = snprintf(a->sun_path + 1, sizeof a->sun_path - 1, "hexforce-bench-%d-%s%d", (int)getpid(),
                         what, b);
  return (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + (size_t)n);
}

static int bound_dgram(const struct sockaddr_un *a, socklen_t len)
{
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  if (fd < 0 || bind(fd, (const struct sockaddr *)a, len) != 0) {
    perror("hexforce-bench-loop: AF_UNIX datagram socket");
    exit(1);
  }
  return fd;
}

/* The baseline: a socketpair per bus. */
static void open_per_bus(void)
{
  char err[512];
  int fds[JM_MAX_BUSES];
  for (int b = 0; b < map.nbus; b++) {
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv) != 0) {
      perror("socketpair");
      exit(1);
    }
    fds[b] = sv[0];
    per_bus.peer[b] = sv[1];
  }
  per_bus.io = MIO_OpenFds(&map, fds, NULL, err, sizeof err);
  if (!per_bus.io) {
    fprintf(stderr, "hexforce-bench-loop: %s\n", err);
    exit(1);
  }
}

/* The daemon's way: bus b receives on its own socket, every frame leaves
 * by one unconnected socket addressed to bus b's far end. */
static void open_shared(void)
{
  char err[512];
  static struct sockaddr_un far[JM_MAX_BUSES];
  const void *dests[JM_MAX_BUSES];
  int rx[JM_MAX_BUSES];
  socklen_t len = 0;
  for (int b = 0; b < map.nbus; b++) {
    struct sockaddr_un own;
    const socklen_t own_len = bench_address(&own, "rx", b);
    rx[b] = bound_dgram(&own, own_len);
    len = bench_address(&far[b], "far", b);
    shared.peer[b] = bound_dgram(&far[b], len);
    if (connect(shared.peer[b], (const struct sockaddr *)&own, own_len) != 0) {   /* the replies' way */
      perror("hexforce-bench-loop: connect");
      exit(1);
    }
    dests[b] = &far[b];
  }
  const int send_fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  shared.io = send_fd < 0 ? NULL : MIO_OpenShared(&map, rx, send_fd, dests, len, NULL, err, sizeof err);
  if (!shared.io) {
    fprintf(stderr, "hexforce-bench-loop: %s\n", send_fd < 0 ? strerror(errno) : err);
    exit(1);
  }
}

static void report(const char *name, double *x, int n, const char *unit, double scale)
{
  const double p50 = quantile(x, n, 0.5), p99 = quantile(x, n, 0.99);
  printf("  %-28s median %8.2f %s   p99 %8.2f %s   max %8.2f %s\n", name, p50 * scale, unit,
         p99 * scale, unit, x[n - 1] * scale, unit);
}

/* Part 1: the tick by stage, the daemon's bus path and the baseline's
 * alternately. */
static void tick_stages(int ticks, double period)
{
  for (int k = 0; k < 500; k++)   /* warm-up: caches, the solver's warm start, RUNNING */
    one_tick(k % 2 ? &shared : &per_bus, k * 0.002, k + 1, 1.0 + k * period, NULL, 1);
  enum { DECODE, SOLVE, ENCODE, SEND, TOTAL, IK, REPLIES, SEND_BASE, TOTAL_BASE, NSTAT };
  double *st[NSTAT];
  for (int i = 0; i < NSTAT; i++)
    st[i] = malloc(sizeof(double) * (size_t)ticks);
  int infeasible = 0, n_shared = 0, n_base = 0;
  for (int k = 0; k < 2 * ticks; k++) {
    tick_times tt;
    const int base = k % 2 == 0;
    one_tick(base ? &per_bus : &shared, (500 + k) * 0.002, 501 + k, 1.0 + (500 + k) * period, &tt, 1);
    if (base) {
      st[SEND_BASE][n_base] = tt.send;
      st[TOTAL_BASE][n_base++] = tt.total;
      continue;
    }
    st[DECODE][n_shared] = tt.decode;
    st[SOLVE][n_shared] = tt.solve;
    st[ENCODE][n_shared] = tt.encode;
    st[SEND][n_shared] = tt.send;
    st[TOTAL][n_shared] = tt.total;
    st[IK][n_shared] = tt.ik;
    st[REPLIES][n_shared++] = tt.replies;
    infeasible += CTL_Result(ctl)->status != FD_OK;
  }
  printf("tick CPU time over %d ticks of the crawl (%.1f gait cycles; %d ticks not ok; state %s), "
         "each between two of the baseline's:\n",
         ticks, 2 * ticks * 0.002 / PC_Period(&scenario), infeasible, SAF_StateName(CTL_State(ctl)));
  report("between ticks: replies read", st[REPLIES], ticks, "us", 1e-3);
  report("receive (state decoded)", st[DECODE], ticks, "us", 1e-3);
  report("solve (IK + forces)", st[SOLVE], ticks, "us", 1e-3);
  report("  of which IK (alone)", st[IK], ticks, "us", 1e-3);
  report("encode (safety, setpoints)", st[ENCODE], ticks, "us", 1e-3);
  report("send (1 sendmmsg, all buses)", st[SEND], ticks, "us", 1e-3);
  report("total: state -> kernel", st[TOTAL], ticks, "us", 1e-3);
  report("baseline: send (6 sendmmsg)", st[SEND_BASE], ticks, "us", 1e-3);
  report("baseline: total", st[TOTAL_BASE], ticks, "us", 1e-3);
  const double tick_p50 = quantile(st[TOTAL], ticks, 0.5) * 1e-3, tick_p99 = quantile(st[TOTAL], ticks, 0.99) * 1e-3;
  const double base_p50 = quantile(st[TOTAL_BASE], ticks, 0.5) * 1e-3;
  printf("  target: median <= 10 us: %s (%.2f); p99 <= 30 us: %s (%.2f)\n", tick_p50 <= 10 ? "met" : "MISSED",
         tick_p50, tick_p99 <= 30 ? "met" : "MISSED", tick_p99);
  printf("  target: median <= 4 us, the baseline's %.2f us in this run: %s (%.2f us, %.2f x faster)\n",
         base_p50, tick_p50 <= 4 ? "met" : "MISSED", tick_p50, base_p50 / tick_p50);
  printf("  (AF_UNIX sockets of this process stand in for CAN here)\n");

}

/* Background load (--load), on threads of their own at normal priority:
 * a CPU hog, and a flood of body states over LCM (loopback multicast, ttl
 * 0) into the daemon's own LCM thread, whose ring the loop empties at each
 * wake as the daemon does (into a second controller, so that the flood
 * costs what it costs without steering the ticks). */
#define FLOOD_URL "udpm://239.255.76.67:7671?ttl=0"
#define FLOOD_PERIOD_NS 100000L   /* 10 kHz: 20 x the daemon's rate */
static ith *flood_lth;
static controller *flood_sink;
static hth_thread load_threads[2];   /* the hog and the flood */

static void *hog(void *arg)
{
  (void)arg;
  volatile uint64_t x = 0;
  while (!HTH_Stopping(&load_threads[0]))
    x++;
  return NULL;
}

static void *flood(void *arg)
{
  lio *pub = arg;
  uint8_t buf[2048];
  const struct timespec pause = {0, FLOOD_PERIOD_NS};
  for (int64_t seq = 1; !HTH_Stopping(&load_threads[1]); seq++) {
    hexforce_body_state_t m;
    crawl_state((double)(seq % 100000) * 0.002, seq, &m);
    const int n = hexforce_body_state_t_encode(buf, 0, sizeof buf, &m);
    if (n > 0)
      LIO_PublishRaw(pub, LIO_CH_BODY_STATE, buf, n);
    nanosleep(&pause, NULL);
  }
  return NULL;
}

static lio *flood_pub;
static cgt_gate *flood_gate;

static void start_load(const hf_daemon_settings *set)
{
  char err[512];
  flood_gate = CGT_Initialise(0);
  flood_sink = CTL_Initialise(&robot, &map, set, 0, err, sizeof err);
  flood_lth = flood_gate && flood_sink ? ITH_Start(FLOOD_URL, flood_gate, err, sizeof err) : NULL;
  flood_pub = flood_lth ? LIO_Open(FLOOD_URL, NULL, NULL, err, sizeof err) : NULL;
  if (!flood_pub || HTH_Launch(&load_threads[0], "bench-hog", 64 * 1024, hog, NULL, NULL) != 0 ||
      HTH_Launch(&load_threads[1], "bench-flood", 256 * 1024, flood, flood_pub, NULL) != 0) {
    fprintf(stderr, "hexforce-bench-loop: --load: %s\n", err);
    exit(1);
  }
}

static void stop_load(void)
{
  HTH_Stop(&load_threads[0], 2);
  HTH_Stop(&load_threads[1], 2);
  LIO_Close(flood_pub);
  ITH_Stop(flood_lth);
  CTL_Finalise(flood_sink);
  CGT_Finalise(flood_gate);
}

static void report_tail(const char *name, double *x, long n)
{
  const double p50 = quantile(x, (int)n, 0.5), p99 = quantile(x, (int)n, 0.99), p999 = quantile(x, (int)n, 0.999);
  printf("  %-30s median %7.1f us  p99 %7.1f us  p99.9 %7.1f us  max %8.1f us\n", name, p50 * 1e6, p99 * 1e6,
         p999 * 1e6, x[n - 1] * 1e6);
}

/* Part 2: a bare clock_nanosleep loop and the daemon's loop at the same
 * rate, priority and CPU, in alternating slices of one run so that the
 * machine's drift falls on both alike. Wake latency: woken after the
 * scheduled time; wake to send: from the scheduled time to the frames
 * handed to the kernel; missed: later than one period. */
static void wake_latency(double rate, double seconds, int load)
{
  const double period = 1.0 / rate;
  const int slices = 6;
  const long per_slice = (long)(seconds * rate / slices);
  const long total = per_slice * slices;
  double *bare = malloc(sizeof(double) * (size_t)total), *loaded = malloc(sizeof(double) * (size_t)total);
  double *to_send = malloc(sizeof(double) * (size_t)total);
  if (!bare || !loaded || !to_send) {
    fprintf(stderr, "hexforce-bench-loop: out of memory\n");
    exit(1);
  }
  long nb = 0, nl = 0, miss_b = 0, miss_l = 0;
  int64_t seq = 1000000;
  for (int s = 0; s < 2 * slices; s++) {
    const int with_tick = s % 2;
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (long k = 0; k < per_slice; k++) {
      next.tv_nsec += (long)(period * 1e9);
      while (next.tv_nsec >= 1000000000L) {
        next.tv_nsec -= 1000000000L;
        next.tv_sec++;
      }
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
      }
      struct timespec woke;
      clock_gettime(CLOCK_MONOTONIC, &woke);
      const double late = (double)(woke.tv_sec - next.tv_sec) + 1e-9 * (double)(woke.tv_nsec - next.tv_nsec);
      if (!with_tick) {
        bare[nb++] = late;
        miss_b += late > period;
        continue;
      }
      loaded[nl] = late;
      miss_l += late > period;
      if (flood_lth)
        ITH_Take(flood_lth, flood_sink);
      const double now = (double)woke.tv_sec + 1e-9 * woke.tv_nsec;
      tick_times tt;
      one_tick(&shared, (double)(seq % 100000) * 0.002, seq, now, &tt, 0);
      to_send[nl++] = (double)(tt.sent_ns - ((int64_t)next.tv_sec * 1000000000 + next.tv_nsec)) * 1e-9;
      seq++;
    }
  }
  printf("wake-up at %.0f Hz, %.0f s each, in %d alternating slices; background: %s:\n", rate, seconds, slices,
         load ? "a CPU hog thread and 10 kHz of body states through the LCM thread" : "none (--load adds one)");
  report_tail("bare loop: wake", bare, nb);
  report_tail("daemon's loop: wake", loaded, nl);
  report_tail("daemon's loop: wake to send", to_send, nl);
  const double bp99 = quantile(bare, (int)nb, 0.99), lp99 = quantile(loaded, (int)nl, 0.99);
  const double sp99 = quantile(to_send, (int)nl, 0.99);
  printf("  missed ticks (late > 1 period): bare %ld, daemon's loop %ld\n", miss_b, miss_l);
  if (flood_lth)
    printf("  the flood: %lld body states taken by the daemon's loop, %llu dropped from the LCM thread's ring\n",
           (long long)CTL_Counters(flood_sink)->inputs_received, (unsigned long long)ITH_Dropped(flood_lth));
  printf("  target: wake to send p99 <= bare wake p99 + 30 us: %s (%.1f against %.1f us)\n",
         sp99 <= bp99 + 30e-6 ? "met" : "MISSED", sp99 * 1e6, (bp99 + 30e-6) * 1e6);
  printf("  target: wake p99 <= 1.2 x bare: %s (%.2f x); missed <= bare's: %s\n",
         lp99 <= 1.2 * bp99 ? "met" : "MISSED", lp99 / bp99, miss_l <= miss_b ? "met" : "MISSED");
  free(bare);
  free(loaded);
  free(to_send);
}

typedef struct {
  const char *config;
  double seconds, rate;
  int ticks, load;
} loop_options;

static void loop_usage(FILE *f)
{
  fputs("usage: hexforce-bench-loop --config FILE [--ticks N] [--seconds S] [--rate HZ] [--load]\n", f);
}

static const cli_option LOOP_OPTIONS[] = {
    {.name = "config", .kind = CLI_STRING, .offset = offsetof(loop_options, config)},
    {.name = "seconds", .kind = CLI_DOUBLE, .offset = offsetof(loop_options, seconds), .min = 0, .max = 1e6,
     .flags = CLI_MIN_OPEN, .expect = "seconds > 0"},
    {.name = "rate", .kind = CLI_DOUBLE, .offset = offsetof(loop_options, rate), .min = 10, .max = 5000,
     .expect = "10..5000 Hz"},
    {.name = "ticks", .kind = CLI_INT, .offset = offsetof(loop_options, ticks), .min = 100, .max = 1e9,
     .expect = "100 or more"},
    {.name = "load", .kind = CLI_FLAG, .offset = offsetof(loop_options, load)},
};
static const cli_spec LOOP_SPEC = CLI_SPEC("hexforce-bench-loop", loop_usage, LOOP_OPTIONS);

int main(int argc, char **argv)
{
  loop_options o = {.seconds = 60.0, .rate = 1000.0, .ticks = 20000};
  const int first = CLI_Parse(&LOOP_SPEC, argc, argv, &o);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (first < argc) return CLI_Fail(&LOOP_SPEC, "unexpected argument '%s'", argv[first]);
  if (!o.config) return CLI_Fail(&LOOP_SPEC, "--config FILE is needed");
  const char *config = o.config;
  const double seconds = o.seconds, rate = o.rate;
  const int ticks = o.ticks, load = o.load;
  char err[512];
  static hf_config cfg;
  if (RCFG_LoadConfig(config, &cfg, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-bench-loop: %s\n", err);
    return 2;
  }
  if (!cfg.have_joint_map) {
    fprintf(stderr, "hexforce-bench-loop: %s: joints: missing\n", config);
    return 2;
  }
  robot = cfg.robot;
  map = cfg.map;
  hf_daemon_settings set = cfg.daemon;
  if (DEMU_Init(&drives, &map) != 0) {
    fprintf(stderr, "hexforce-bench-loop: a joint's protocol has no drive emulation\n");
    return 2;
  }
  set.auto_enable = 1;
  set.auto_recover = 1;   /* part 2 moves from simulated to real time */
  set.motor_timeout_s = 0.0;   /* part 2 has no replies */
  set.input_timeout_s = 1.0;
  ctl = CTL_Initialise(&robot, &map, &set, 0, err, sizeof err);
  if (!ctl) {
    fprintf(stderr, "hexforce-bench-loop: %s\n", err);
    return 2;
  }
  CTL_SetClock(ctl, CLK_MonoNs);
  open_per_bus();
  open_shared();
  PC_SetPaperDefaults(&scenario);
  if (load)
    start_load(&set);   /* before SCHED_FIFO: its threads stay on the normal scheduler */
  const int fifo = sched_setscheduler(0, SCHED_FIFO, &(struct sched_param){.sched_priority = 50}) == 0;
  const int locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  printf("hexforce-bench-loop: %s; SCHED_FIFO %s, mlockall %s\n", config, fifo ? "on" : "off (not permitted)",
         locked ? "on" : "off");

  tick_stages(ticks, 1.0 / rate);
  wake_latency(rate, seconds, load);
  if (load)
    stop_load();
  MIO_Close(per_bus.io);
  MIO_Close(shared.io);
  CTL_Finalise(ctl);
  return 0;
}

/* A tiny planner built against the installed hexforce -dev side (by
 * tests/cli/test_install.py, with pkg-config and with find_package): it loads
 * the robot model named on its command line, solves the paper's tripod
 * through libhexforce, and publishes the body state a planner would send
 * hexforced, over LCM's memq:// provider to a subscriber of its own, which
 * must receive it whole. Prints "planner: ok ..." and exits 0, else 1. */
#include <lcm/lcm.h>
#include <math.h>
#include <stdio.h>

#include <hexforce/config/robot_config.h>
#include <hexforce/control/fdist.h>
#include <hexforce/hexforce_body_state_t.h>

static int received;

static void on_state(const lcm_recv_buf_t *rb, const char *ch, const hexforce_body_state_t *m, void *user)
{
  (void)rb; (void)ch; (void)user;
  received = m->seq == 42 && fabs(m->load[2] + 250.0) < 1e-12;
}

int main(int argc, char **argv)
{
  if (argc != 2) {
    fprintf(stderr, "usage: planner ROBOT.yaml\n");
    return 2;
  }
  hf_robot robot;
  char err[512];
  if (RCFG_Load(argv[1], &robot, err, sizeof err) != 0) {
    fprintf(stderr, "planner: %s\n", err);
    return 1;
  }
  fd_problem p = {0};
  const double hips[6][2] = {{0, 0.25}, {0.305, -0.25}, {-0.305, -0.25}, {0, -0.25}, {0.305, 0.25}, {-0.305, 0.25}};
  for (int j = 0; j < 6; j++) {
    const double a = atan2(hips[j][1], hips[j][0]);
    p.feet[j][0] = hips[j][0] + 0.1 * cos(a);
    p.feet[j][1] = hips[j][1] + 0.1 * sin(a);
    p.feet[j][2] = -0.35;
    p.mode[j] = j < 3 ? HF_MODE_STANCE : HF_MODE_SWING;
  }
  const double load[6] = {-5, 10, -250, 3, 1, 2};
  for (int k = 0; k < 6; k++)
    p.load[k] = load[k];
  fd_solver *s = FD_Create();
  fd_result r;
  const fd_status st = FD_Solve(s, &robot, &p, HF_METHOD_AUTO, &r);
  FD_Destroy(s);
  if (st != FD_OK) {
    FD_DescribeResult(&r, err, sizeof err);
    fprintf(stderr, "planner: %s\n", err);
    return 1;
  }
  lcm_t *lcm = lcm_create("memq://");
  hexforce_body_state_t_subscribe(lcm, "HEXFORCE_BODY_STATE", on_state, NULL);
  hexforce_body_state_t m = {0};
  m.seq = 42;
  m.orientation[0] = 1.0;
  m.position[2] = 0.35;
  for (int j = 0; j < 6; j++) {
    for (int k = 0; k < 3; k++)
      m.feet[j][k] = p.feet[j][k];
    m.mode[j] = (int8_t)p.mode[j];
  }
  for (int k = 0; k < 6; k++)
    m.load[k] = load[k];
  m.delta = 1.0;
  hexforce_body_state_t_publish(lcm, "HEXFORCE_BODY_STATE", &m);
  lcm_handle_timeout(lcm, 1000);
  lcm_destroy(lcm);
  if (!received) {
    fprintf(stderr, "planner: the body state did not come back whole\n");
    return 1;
  }
  printf("planner: ok, %s, leg 1 %.2f %.2f %.2f N, body state published\n", FD_StatusName(st),
         r.forces[0][0], r.forces[0][1], r.forces[0][2]);
  return 0;
}

/*
 * sim_model.c: the MJCF of a robot configuration (see sim_model.h).
 */
#include "sim_replay/sim/sim_model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>

void SMD_Defaults(const hf_robot *robot, smd_params *p)
{
  p->total_mass = 250.0 / 9.81;
  const int given = robot->femur_mass > 0.0 && robot->tibia_mass > 0.0;
  p->femur_mass = given ? robot->femur_mass : 0.05;
  p->tibia_mass = given ? robot->tibia_mass : 0.05;
  p->foot_radius = 0.02;
  p->belly_depth = robot->l1 + 0.04;   /* the femur joints and the links' radius clear */
  p->armature = 0.005;
  p->damping = 0.05;
  /* the joints' friction the configuration states (the daemon feeds it
   * forward), or one it does not know */
  p->frictionloss = robot->joint_friction > 0.0 ? robot->joint_friction : 0.1;
  p->slope = 0.0;
  p->slope_heading = 0.0;
  p->timestep = 0.001;
  p->ground_mu = robot->mu;
}

typedef struct {
  char *buf;
  size_t len, n;
} writer;

static void put(writer *w, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(writer *w, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  const int k = vsnprintf(w->n < w->len ? w->buf + w->n : NULL, w->n < w->len ? w->len - w->n : 0,
                          fmt, ap);
  va_end(ap);
  if (k > 0)
    w->n += (size_t)k;
}

/* A thin link from its joint along +x: capsule, mass at mid-length. */
static void link(writer *w, double length, double mass, double radius, double end)
{
  const double i_axial = 0.5 * mass * radius * radius;
  const double i_cross = mass * length * length / 12.0;
  put(w, "<inertial pos=\"%.6f 0 0\" mass=\"%.6f\" diaginertia=\"%.3e %.3e %.3e\"/>\n", length / 2,
      mass, i_axial, i_cross, i_cross);
  /* class limb: touching the ground with a leg is a fall (contype 2) */
  put(w, "<geom class=\"limb\" type=\"capsule\" fromto=\"0 0 0 %.6f 0 0\" size=\"%.4f\"/>\n", end,
      radius);
}

static void leg(writer *w, const hf_robot *r, const smd_params *p, int j)
{
  const hf_leg_model *l = &r->leg[j];
  const int n = j + 1;
  put(w, "<body name=\"hip%d\" pos=\"%.6f %.6f %.6f\" euler=\"0 0 %.9f\">\n", n, l->hip[0], l->hip[1],
      l->hip[2], l->yaw);
  /* the yaw joint's own small mass (MuJoCo needs mass behind every joint) */
  put(w, "<inertial pos=\"0 0 0\" mass=\"0.01\" diaginertia=\"1e-5 1e-5 1e-5\"/>\n");
  put(w, "<joint name=\"q%d1\" axis=\"0 0 1\" range=\"%.6f %.6f\"/>\n", n, l->q_min[0], l->q_max[0]);
  put(w, "<body name=\"femur%d\" pos=\"0 0 %.6f\">\n", n, -r->l1);
  /* q2 > 0 turns the femur's tip down: +x towards -z is positive about +y */
  put(w, "<joint name=\"q%d2\" axis=\"0 1 0\" range=\"%.6f %.6f\"/>\n", n, l->q_min[1], l->q_max[1]);
  link(w, r->l2, p->femur_mass, 0.015, r->l2);
  put(w, "<body name=\"tibia%d\" pos=\"%.6f 0 0\">\n", n, r->l2);
  put(w, "<joint name=\"q%d3\" axis=\"0 1 0\" range=\"%.6f %.6f\"/>\n", n, l->q_min[2], l->q_max[2]);
  /* the tibia's shape stops at the foot: the foot alone meets the ground */
  link(w, r->l3, p->tibia_mass, 0.012, r->l3 - p->foot_radius);
  put(w, "<geom name=\"foot%d\" class=\"foot\" type=\"sphere\" pos=\"%.6f 0 0\" size=\"%.4f\"/>\n", n,
      r->l3, p->foot_radius);
  put(w, "</body>\n</body>\n</body>\n");
}

int SMD_Write(const hf_robot *r, const smd_params *p, char *buf, size_t len)
{
  writer w = {buf, len, 0};
  const double legs = 6.0 * (p->femur_mass + p->tibia_mass + 0.01);
  const double m = p->total_mass - legs;
  double ax = 0, ay = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    ax = fmax(ax, fabs(r->leg[j].hip[0]));
    ay = fmax(ay, fabs(r->leg[j].hip[1]));
  }
  const double sx = ax > 0 ? ax : 0.1, sy = ay > 0 ? ay : 0.1, sz = 0.03;
  put(&w, "<mujoco model=\"hexforce\">\n<compiler angle=\"radian\" autolimits=\"true\"/>\n");
  /* elliptic cones with a high impedance ratio and noslip iterations: a
   * foot under the body's weight neither sinks (a light link on soft
   * default contacts sank 8 mm) nor creeps (docs/physics.md) */
  put(&w, "<option timestep=\"%.6f\" gravity=\"0 0 %.6f\" integrator=\"implicitfast\" "
          "cone=\"elliptic\" impratio=\"10\" noslip_iterations=\"5\"/>\n", p->timestep, -r->gravity);
  put(&w, "<default>\n<joint damping=\"%.6f\" armature=\"%.6f\" frictionloss=\"%.6f\"/>\n"
          "<geom contype=\"0\" conaffinity=\"0\"/>\n"
          "<default class=\"foot\"><geom contype=\"1\" conaffinity=\"0\" condim=\"3\" "
          "friction=\"%.6f 0.005 0.0001\" solref=\"0.002 1\" solimp=\"0.95 0.99 0.001\"/></default>\n"
          "<default class=\"limb\"><geom contype=\"2\" conaffinity=\"0\"/></default>\n</default>\n",
      p->damping, p->armature, p->frictionloss, p->ground_mu);
  put(&w, "<worldbody>\n");
  /* the ground: feet (1) and body or limbs (2) touch it */
  put(&w, "<geom name=\"ground\" type=\"plane\" size=\"50 50 0.1\" contype=\"0\" conaffinity=\"3\" "
          "friction=\"%.6f 0.005 0.0001\" axisangle=\"%.9f %.9f 0 %.9f\"/>\n",
      p->ground_mu, -sin(p->slope_heading), cos(p->slope_heading), -p->slope);
  put(&w, "<body name=\"torso\" pos=\"0 0 0.5\">\n<freejoint name=\"root\"/>\n");
  put(&w, "<inertial pos=\"0 0 0\" mass=\"%.6f\" diaginertia=\"%.6f %.6f %.6f\"/>\n", m,
      m / 12.0 * (4 * sy * sy + 4 * sz * sz), m / 12.0 * (4 * sx * sx + 4 * sz * sz),
      m / 12.0 * (4 * sx * sx + 4 * sy * sy));
  put(&w, "<geom class=\"limb\" type=\"box\" size=\"%.6f %.6f %.6f\"/>\n", sx, sy, sz);
  /* the belly the robot rests on before it stands up and after it sits
   * down, below the femurs' joints (massless: the inertial above is the
   * body's; it touches the ground only when the body is that low) */
  const double belly = fmax(p->belly_depth - sz, 0.005);
  put(&w, "<geom name=\"belly\" class=\"limb\" type=\"box\" pos=\"0 0 %.6f\" size=\"%.6f %.6f %.6f\"/>\n",
      -(p->belly_depth - belly), 0.5 * sx, 0.5 * sy, belly);
  for (int j = 0; j < HF_LEGS; j++)
    leg(&w, r, p, j);
  put(&w, "</body>\n</worldbody>\n</mujoco>\n");
  return (int)w.n;
}

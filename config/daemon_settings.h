/*
 * daemon_settings.h: the `daemon:` section of the configuration file, what
 * hexforced's loop, safety and I/O need beyond the robot and the joint map.
 * Plain data with documented defaults; config/robot_config.c fills it from
 * YAML (RCFG_LoadDaemon), daemon/ uses it.
 */
#ifndef HEXFORCE_CONFIG_DAEMON_SETTINGS_H
#define HEXFORCE_CONFIG_DAEMON_SETTINGS_H

#define HF_LCM_URL_MAX 256
/* udpm on LCM's default group with ttl=0: nothing leaves this host. */
#define HF_DEFAULT_LCM_URL "udpm://239.255.76.67:7667?ttl=0"

typedef struct {
  double rate_hz;              /* control loop rate (500) */
  int publish_divisor;         /* joint commands, forces, joint state every Nth tick (1) */
  double status_hz;            /* status messages (10) */
  double input_timeout_s;      /* no body state this long: SAFE (0.050) */
  int infeasible_cycles;       /* consecutive infeasible ticks held before SAFE (10) */
  double motor_timeout_s;      /* a motor without process data this long: SAFE, and its
                                * feedback unused; 0 = not checked (0.020) */
  double heartbeat_timeout_s;  /* a CiA 402 drive without a heartbeat this long: SAFE; 0 =
                                * not checked (0.300: three of the 10 Hz heartbeats) */
  double bringup_timeout_s;    /* CiA 402 bring-up: each step's answer within this (0.100) */
  int bringup_tries;           /* ... tries per step before it is a motor fault (3) */
  int auto_enable;             /* RUNNING without an enable command, once, on the
                                * first fresh valid input (0) */
  int auto_recover;            /* SAFE -> RUNNING when valid input returns (0) */
  double damping_kd;           /* SAFE: Kp 0, this Kd, tau 0 (1.0) */
  double stance_kd;            /* stance and unloading legs: torque with this Kd (0.5) */
  double swing_kp, swing_kd;   /* swing legs: position targets with these gains (30, 1.0) */
  double quaternion_tolerance; /* | |q| - 1 | above this: the state is rejected (1e-3) */
  int sched_priority;          /* SCHED_FIFO priority, 0: leave the scheduler alone (50) */
  int cpu;                     /* pin the loop to this CPU, -1: no affinity (-1) */
  int helper_cpu;              /* pin the other threads (LCM, gate, logger, bus keeper) to this
                                * CPU, -1: no affinity (-1) */
  int publisher_priority;      /* the LCM publisher thread's SCHED_FIFO priority, 0: the
                                * normal scheduler, -1: one below sched_priority (-1) */
  int lock_memory;             /* mlockall when permitted (1) */
  int one_sendmmsg;            /* every bus's frames in one sendmmsg, else one per bus (0) */
  char lcm_url[HF_LCM_URL_MAX];
  char command_key[256];       /* key file for signed ENABLE / CLEAR_FAULT ("": none) */
  char state_file[256];        /* e-stop latch and command counter across restarts ("":
                                * $STATE_DIRECTORY/state under systemd, else none) */
  int allow_unauthenticated;   /* without a key: accept unsigned ENABLE / CLEAR_FAULT (0) */
  double torque_scale;         /* every joint's torque limit x this, for bring-up (1); a
                                * signed SET_TORQUE_SCALE in the state file lowers it */
} hf_daemon_settings;

/* The smallest torque scale, from the configuration or a command. */
#define DSET_TORQUE_SCALE_MIN 0.001

/* Fills *s with the defaults above. */
void DSET_SetDefaults(hf_daemon_settings *s);

/* The multicast TTL an LCM URL asks for. Returns, for udpm, its ttl= option
 * (0, LCM's own default, when absent: nothing leaves this host); -1 for
 * another provider (memq, file: no multicast); -2 for a ttl that is not a
 * whole number in 0..255. */
int DSET_LcmTtl(const char *url);

#endif

/*
 * log_level.h: the severities of log lines, as sd-daemon(3) numbers them
 * (a "<N>" prefix journald reads). Pure: the controller's events carry one.
 */
#ifndef HEXFORCE_DAEMON_LOG_LEVEL_H
#define HEXFORCE_DAEMON_LOG_LEVEL_H

typedef enum {
  SYS_ERR = 3,       /* the robot is stopped, or something it needs failed */
  SYS_WARNING = 4,   /* a fault, a refusal, a degradation */
  SYS_NOTICE = 5,    /* a normal but significant change: a state, a start */
  SYS_INFO = 6       /* what an operator may want to trace */
} sys_level;

#endif

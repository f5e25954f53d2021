/* answer_file.c: the daemon's answers file (see answer_file.h). */
#include "sim_replay/replay/answer_file.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int RA_Write(FILE *out, const ra_answer *a)
{
  int bad = fprintf(out, "%lld %ld", (long long)a->utime, a->state) < 0;
  for (int m = 0; m < JM_MOTORS; m++)
    bad |= fprintf(out, " %.9g", a->tau[m]) < 0;
  for (int m = 0; m < JM_MOTORS; m++)
    bad |= fprintf(out, " %.9g", a->kp[m]) < 0;
  bad |= fputc('\n', out) == EOF;
  return bad ? -1 : 0;
}

/* One line into *a. Returns 0, or -1 with what is wrong in why. */
static int parse_line(char *line, ra_answer *a, char *why, size_t why_len)
{
  char *p = line, *end;
  errno = 0;
  a->utime = strtoll(p, &end, 10);
  if (end == p || errno) {
    snprintf(why, why_len, "utime: not an integer");
    return -1;
  }
  p = end;
  a->state = strtol(p, &end, 10);
  if (end == p || errno || a->state < -1) {
    snprintf(why, why_len, "state: not an integer >= -1");
    return -1;
  }
  p = end;
  for (int k = 0; k < 2 * JM_MOTORS; k++) {
    const double x = strtod(p, &end);
    if (end == p || !isfinite(x)) {
      snprintf(why, why_len, "%s of joint %d.%d: %s", k < JM_MOTORS ? "tau" : "kp",
               k % JM_MOTORS / 3 + 1, k % 3 + 1, end == p ? "missing" : "not finite");
      return -1;
    }
    if (k < JM_MOTORS)
      a->tau[k] = x;
    else
      a->kp[k - JM_MOTORS] = x;
    p = end;
  }
  while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')
    p++;
  if (*p) {
    snprintf(why, why_len, "more than %d values", 2 + 2 * JM_MOTORS);
    return -1;
  }
  return 0;
}

int RA_PathBeside(const char *record, char *out, size_t len)
{
  const int n = snprintf(out, len, "%s.answers", record);
  if (n < 0 || (size_t)n >= len) {
    if (len)
      out[0] = '\0';
    return -1;
  }
  return 0;
}

long RA_Load(const char *path, ra_answer **out, char *err, size_t err_len)
{
  *out = NULL;
  FILE *in = fopen(path, "r");
  if (!in) {
    snprintf(err, err_len, "%s: %s", path, strerror(errno));
    return -1;
  }
  long n = 0, cap = 0, lineno = 0;
  ra_answer *all = NULL;
  char line[2048];
  while (fgets(line, sizeof line, in)) {
    lineno++;
    if (line[0] == '\n' || line[0] == '#')
      continue;
    if (n == cap) {
      cap = cap ? 2 * cap : 4096;
      ra_answer *na = realloc(all, sizeof *all * (size_t)cap);
      if (!na) {
        snprintf(err, err_len, "%s:%ld: out of memory", path, lineno);
        goto failed;
      }
      all = na;
    }
    char why[96];
    if (parse_line(line, &all[n], why, sizeof why) != 0) {
      snprintf(err, err_len, "%s:%ld: %s", path, lineno, why);
      goto failed;
    }
    n++;
  }
  fclose(in);
  *out = all;
  return n;
failed:
  fclose(in);
  free(all);
  return -1;
}

int RA_NoteSeq(ra_seq_map *m, int64_t seq, long state)
{
  if (seq != m->n + 1)
    return -1;
  if (m->n == m->cap) {
    const long cap = m->cap ? 2 * m->cap : 8192;
    long *ns = realloc(m->state, sizeof *ns * (size_t)cap);
    if (!ns)
      return -1;
    m->state = ns;
    m->cap = cap;
  }
  m->state[m->n++] = state;
  return 0;
}

long RA_StateOfSeq(const ra_seq_map *m, int64_t seq)
{
  return seq >= 1 && seq <= m->n ? m->state[seq - 1] : -1;
}

void RA_FreeSeqMap(ra_seq_map *m)
{
  free(m->state);
  memset(m, 0, sizeof *m);
}

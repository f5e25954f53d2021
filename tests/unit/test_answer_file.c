/* test_answer_file.c: the daemon's answers file (sim_replay/replay/answer_file.c):
 * what the replay writes the verifier reads back, every malformed line is
 * refused with its file:line and what is wrong, and body-state seqs map to
 * the crawl states the player published. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sim_replay/replay/answer_file.h"
#include "test_util.h"

static char path[64];

static void setup(void)
{
  snprintf(path, sizeof path, "/tmp/hexforce-answers-XXXXXX");
  const int fd = mkstemp(path);
  ck_assert_int_ge(fd, 0);
  close(fd);
}

static void teardown(void) { unlink(path); }

static void write_text(const char *text)
{
  FILE *f = fopen(path, "w");
  ck_assert_ptr_nonnull(f);
  fputs(text, f);
  fclose(f);
}

START_TEST(written_answers_read_back)
{
  ra_answer a[2];
  memset(a, 0, sizeof a);
  for (int k = 0; k < 2; k++) {
    a[k].utime = 1000000 + 2000 * k;
    a[k].state = k ? 369 : -1;
    for (int m = 0; m < JM_MOTORS; m++) {
      a[k].tau[m] = (m - 9) * 1.234567891 + k;
      a[k].kp[m] = m % 3 == 0 && k ? 30.0 : 0.0;
    }
  }
  FILE *f = fopen(path, "w");
  fputs("# a comment line\n", f);
  for (int k = 0; k < 2; k++)
    ck_assert_int_eq(RA_Write(f, &a[k]), 0);
  fclose(f);
  ra_answer *got;
  char err[256];
  ck_assert_int_eq(RA_Load(path, &got, err, sizeof err), 2);
  for (int k = 0; k < 2; k++) {
    ck_assert_int_eq(got[k].utime, a[k].utime);
    ck_assert_int_eq(got[k].state, a[k].state);
    for (int m = 0; m < JM_MOTORS; m++) {
      ck_assert_double_eq_tol(got[k].tau[m], a[k].tau[m], 1e-8 * (1 + fabs(a[k].tau[m])));
      ck_assert_double_eq(got[k].kp[m], a[k].kp[m]);
    }
  }
  free(got);
}
END_TEST

static void expect_refused(const char *text, const char *want)
{
  write_text(text);
  ra_answer *got = (ra_answer *)1;
  char err[256] = "";
  ck_assert_int_eq(RA_Load(path, &got, err, sizeof err), -1);
  ck_assert_ptr_null(got);
  char full[320];
  snprintf(full, sizeof full, "%s:%s", path, want);
  ck_assert_msg(strstr(err, full) != NULL, "'%s' lacks '%s'", err, full);
}

START_TEST(malformed_lines_are_named)
{
  char line[1024], more[1100];
  int n = snprintf(line, sizeof line, "5 3");
  for (int k = 0; k < 2 * JM_MOTORS; k++)
    n += snprintf(line + n, sizeof line - (size_t)n, " 1.5");
  expect_refused("x 3\n", "1: utime: not an integer");
  expect_refused("# header\n5 -2 1\n", "2: state: not an integer >= -1");
  expect_refused("5 3 1 2\n", "1: tau of joint 1.3: missing");
  snprintf(more, sizeof more, "%s 7\n", line);
  expect_refused(more, "1: more than 38 values");
  /* the 20th value is kp of joint 1.1 */
  char nan_line[1100];
  snprintf(nan_line, sizeof nan_line, "%s\n", line);
  char *p = nan_line;
  for (int k = 0; k < 2 + JM_MOTORS; k++)
    p = strchr(p + 1, ' ');
  memcpy(p + 1, "nan", 3);
  expect_refused(nan_line, "1: kp of joint 1.1: not finite");
  ra_answer *got;
  char err[256];
  ck_assert_int_eq(RA_Load("/nonexistent/answers", &got, err, sizeof err), -1);
  ck_assert_ptr_nonnull(strstr(err, "/nonexistent/answers: No such file"));
  write_text("");
  ck_assert_int_eq(RA_Load(path, &got, err, sizeof err), 0);
  free(got);
}
END_TEST

START_TEST(the_answers_sit_beside_the_recording)
{
  char beside[32];
  ck_assert_int_eq(RA_PathBeside("run/bus.candump", beside, sizeof beside), 0);
  ck_assert_str_eq(beside, "run/bus.candump.answers");
  char small[8];
  ck_assert_int_eq(RA_PathBeside("bus.candump", small, sizeof small), -1);
  ck_assert_str_eq(small, "");
}
END_TEST

START_TEST(seqs_map_to_states)
{
  ra_seq_map m;
  memset(&m, 0, sizeof m);
  for (long s = 1; s <= 20000; s++)
    ck_assert_int_eq(RA_NoteSeq(&m, s, s < 100 ? 0 : s - 99), 0);
  ck_assert_int_eq(RA_NoteSeq(&m, 20002, 5), -1);   /* not the next seq */
  ck_assert_int_eq(RA_StateOfSeq(&m, 1), 0);
  ck_assert_int_eq(RA_StateOfSeq(&m, 100), 1);
  ck_assert_int_eq(RA_StateOfSeq(&m, 20000), 19901);
  ck_assert_int_eq(RA_StateOfSeq(&m, 0), -1);
  ck_assert_int_eq(RA_StateOfSeq(&m, 20001), -1);
  ck_assert_int_eq(RA_StateOfSeq(&m, -3), -1);
  RA_FreeSeqMap(&m);
  ck_assert_int_eq(RA_StateOfSeq(&m, 1), -1);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("replay_answers");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_add_test(tc, written_answers_read_back);
  tcase_add_test(tc, malformed_lines_are_named);
  tcase_add_test(tc, the_answers_sit_beside_the_recording);
  tcase_add_test(tc, seqs_map_to_states);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}

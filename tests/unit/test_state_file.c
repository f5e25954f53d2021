/* test_state_file.c: daemon/io/state_file.c: round trip, the missing file,
 * files that do not parse (named by line), and the atomic replace. */
#include "daemon/io/state_file.h"

#include <stdio.h>
#include <stdlib.h>
#include <signal.h>
#include <string.h>
#include <errno.h>
#include <sys/resource.h>
#include <unistd.h>
#include <sys/stat.h>

#include "test_util.h"

static char dir[64], path[128];

static void setup(void)
{
  snprintf(dir, sizeof dir, "/tmp/hf-state-XXXXXX");
  ck_assert_ptr_nonnull(mkdtemp(dir));
  snprintf(path, sizeof path, "%s/state", dir);
}

static void teardown(void)
{
  char tmp[160];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  unlink(tmp);
  unlink(path);
  rmdir(dir);
}

static void write_file(const char *text)
{
  FILE *f = fopen(path, "w");
  ck_assert_ptr_nonnull(f);
  fputs(text, f);
  fclose(f);
}

START_TEST(round_trip_and_missing)
{
  stf_state st = {1, 99, 1.0};
  char err[256];
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), 0);   /* none yet: the empty state */
  ck_assert(st.estop == 0 && st.counter == 0);
  const stf_state latched = {1, 1765800000123456LL, 1.0};
  ck_assert_int_eq(STF_Save(path, &latched, err, sizeof err), 0);
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), 0);
  ck_assert(st.estop == 1 && st.counter == 1765800000123456LL);
  struct stat sb;
  ck_assert_int_eq(stat(path, &sb), 0);
  ck_assert_int_eq(sb.st_mode & 0777, 0600);
  char tmp[160];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  ck_assert_int_ne(access(tmp, F_OK), 0);   /* renamed, not left behind */
  const stf_state cleared = {0, 1765800000999999LL, 1.0};
  ck_assert_int_eq(STF_Save(path, &cleared, err, sizeof err), 0);
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), 0);
  ck_assert(st.estop == 0 && st.counter == 1765800000999999LL);
}
END_TEST

/* The torque scale an operator set is kept; a file from before it has
 * none, and means 1; a scale that is none is an error (not guessed). */
START_TEST(torque_scale_kept)
{
  stf_state st;
  char err[256];
  const stf_state low = {0, 5, 0.3};
  ck_assert_int_eq(STF_Save(path, &low, err, sizeof err), 0);
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), 0);
  ck_assert(st.estop == 0 && st.counter == 5 && st.torque_scale == 0.3);
  write_file("estop 1\ncounter 12\n");
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), 0);
  ck_assert(st.torque_scale == 1.0);
  const char *bad[] = {"estop 0\ncounter 1\ntorque_scale 0\n", "estop 0\ncounter 1\ntorque_scale 1.5\n",
                       "estop 0\ncounter 1\ntorque_scale nan\n", "estop 0\ncounter 1\ntorque_scale 0.3 x\n"};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    write_file(bad[i]);
    ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), -1);
    ck_assert_msg(strstr(err, ":3: ") != NULL, "%s", err);
  }
}
END_TEST

START_TEST(bad_files_are_errors)
{
  stf_state st;
  char err[256];
  write_file("estop 1\ncounter 12\n");
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), 0);
  write_file("estop 2\ncounter 12\n");
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), -1);
  ck_assert_msg(strstr(err, ":1: estop 2") != NULL, "%s", err);
  write_file("estop 1\ncounter twelve\n");
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), -1);
  ck_assert_msg(strstr(err, ":2: expected") != NULL, "%s", err);
  write_file("estop 1\n");   /* a torn file is not the empty state */
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), -1);
  ck_assert_msg(strstr(err, "incomplete") != NULL, "%s", err);
  write_file("");
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), -1);
  /* a file that opens and cannot be read (a directory: EISDIR at the first
   * read): the read error, named, not a file taken for an empty one */
  unlink(path);
  ck_assert_int_eq(mkdir(path, 0700), 0);
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), -1);
  ck_assert_msg(strstr(err, strerror(EISDIR)) != NULL, "%s", err);
  rmdir(path);
  /* a directory that does not exist: the save fails, naming the path */
  const stf_state s = {1, 1, 1.0};
  ck_assert_int_eq(STF_Save("/nonexistent-hexforce/state", &s, err, sizeof err), -1);
  ck_assert_msg(strstr(err, "/nonexistent-hexforce/state.tmp") != NULL, "%s", err);
}
END_TEST

/* A write that fails (the file size limit: EFBIG, with SIGXFSZ ignored):
 * the save fails, naming the write, the old state untouched, no temporary
 * left behind. Checked in the test's own forked process. */
START_TEST(a_failed_write_keeps_the_old_state)
{
  const stf_state old = {1, 7, 1.0}, new_state = {0, 8, 1.0};
  char err[256];
  ck_assert_int_eq(STF_Save(path, &old, err, sizeof err), 0);
  signal(SIGXFSZ, SIG_IGN);
  const struct rlimit tiny = {4, 4};
  ck_assert_int_eq(setrlimit(RLIMIT_FSIZE, &tiny), 0);
  ck_assert_int_eq(STF_Save(path, &new_state, err, sizeof err), -1);
  ck_assert_msg(strstr(err, ".tmp: write: ") != NULL, "%s", err);
  ck_assert_msg(strstr(err, strerror(EFBIG)) != NULL, "the write's error named: %s", err);
  const struct rlimit none = {RLIM_INFINITY, RLIM_INFINITY};
  setrlimit(RLIMIT_FSIZE, &none);
  stf_state st;
  ck_assert_int_eq(STF_Load(path, &st, err, sizeof err), 0);
  ck_assert(st.estop == 1 && st.counter == 7);
  char tmp[600];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  ck_assert_int_ne(access(tmp, F_OK), 0);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("state_file");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_add_test(tc, round_trip_and_missing);
  tcase_add_test(tc, bad_files_are_errors);
  tcase_add_test(tc, torque_scale_kept);
  tcase_add_test(tc, a_failed_write_keeps_the_old_state);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}

"""hftest: what every Python test of hexforce shares (tests/lib, which each
test puts on sys.path). Here, the verdicts: one "ok" or "FAIL" line a
check, then the plain "N passed, N failed" line that CI reads, and the exit
status. Beside it: frames (the paper robot, body states, MIT frames as the
DBC decodes them), netns (udpm in a network namespace of the test's own,
LCM's Python), timing (every margin of the live tests, native or in the
VM), elf (what the packaging tests ask of a binary)."""
import sys

passes, failures = [], []


def check(cond, what):
    """One verdict, printed at once (a test that hangs later still shows
    what it had judged). Returns whether it held."""
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    (passes if cond else failures).append(what)
    return bool(cond)


def finish():
    """The closing line, then exit 1 if any check failed, else 0."""
    print("%d passed, %d failed" % (len(passes), len(failures)))
    sys.exit(1 if failures else 0)

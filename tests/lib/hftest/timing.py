"""The timing margins of the tests that run hexforced live, in one place.

Natively the figures are the daemon's own defaults or near them. In tests/vm
(HEXFORCE_IN_VM=1) the guest is a TCG-emulated CPU that stalls now and then
for up to about a second (seen most on a loaded host), so the daemon's
timeouts are raised there and the tests judge behaviour (what reached the
bus, what the daemon counted and logged), never timing. Every wait for a
condition ends at a timeout from here: a test never sleeps and then reads.
"""
import os

IN_VM = os.environ.get("HEXFORCE_IN_VM") == "1"

# waiting for something the daemon reports (a status, a counter, a log line)
WAIT_S = 10.0 if IN_VM else 3.0
# a state file write (an fsync) on a loaded machine's disk: over 3 s seen
# while other tests built and wrote beside it, and over 25 s (a loaded
# fresh-clone run at a496ed2, while test_install's cpack wrote a .deb beside
# it: the e-stop had acted, its second record was still in fsync at the
# daemon's stop). Only a failing wait lasts this long.
DISK_S = 120.0
# from the daemon's start to its loop running (mlockall over the VM's 9p share)
START_S = 30.0
# the daemon's timeouts in the configs the integration tests write: its
# defaults natively (50, 50, 300, 100 ms), raised in the VM, where a stall of
# the guest longer than the input or motor timeout would make a correct run
# leave RUNNING, which the verifier fails (400 ms was seen to be too short:
# every emulated CiA 402 drive silent at once; CiA 402 heartbeats: the
# emulator's 10 Hz ones stall with the guest, 1 s seen)
VM_DAEMON_TIMEOUTS = ("  input_timeout_ms: 1000\n  motor_timeout_ms: 1000\n  heartbeat_timeout_ms: 3000\n"
                      "  bringup_timeout_ms: 1000\n")
INPUT_TIMEOUT_MS = 1000 if IN_VM else 50
# the stale test's pause (crawl time T:DURATION), longer than the input
# timeout, and the cycles it plays so that RUNNING returns well before the end
STALE_PAUSE = "1.0:1.5" if IN_VM else "1.0:0.6"
STALE_CYCLES = "1.0" if IN_VM else "0.6"
# the mute tests (a drive silent from crawl time 1.0 s): long enough that the
# motor timeout has passed well before the recording ends, where the bus is
# judged (damping, no torque)
MUTE_CYCLES = "1.0" if IN_VM else "0.5"
# the verifier's largest gap between two setpoints of a motor
GAP_MS = 1000 if IN_VM else 50   # as long as the timeouts: a stall is not a defect there
# how long after an injected fault ends (input back, fault reset) the daemon
# may take to be RUNNING again, for the verifier's declared windows
RECOVER_S = 1.5 if IN_VM else 0.5
# the physics tests' daemon: in lockstep the sim publishes each body state
# after its period of physics, which in the TCG guest on a loaded host took
# longer than 400 ms now and then (the walk went SAFE, stale, and fell)
PHYSICS_TIMEOUT_MS = 3000 if IN_VM else 1000
# and its CiA 402 heartbeat timeout: the sim's 10 Hz heartbeats go by the
# guest's wall clock, which stalls with it (a 302 ms gap failed the CiA 402
# walk of a loaded CI run at the default 300 ms); natively the default
PHYSICS_HEARTBEAT_TIMEOUT_MS = 3000 if IN_VM else 300
# where a test judges how the daemon treats some input (non-finite states),
# not how it times out: its input timeout, so that a publisher stalled by a
# loaded machine (past 50 ms: seen in test_faults' NaN storm) is not taken
# for stale input
BEHAVIOUR_INPUT_TIMEOUT_MS = 1000
# the loop rate of the integration tests (daemon and replay): 500 Hz
# natively; in the VM 250 Hz, since the emulated CPU is the limit there:
# at 500 Hz the replay (18 drives emulated, six buses recorded) took a whole
# vCPU and the daemon 80 % of the other (top in the guest), and with the
# guest saturated its softirq work, LCM and the tests' threads stalled for
# seconds (a 0.5 s sleep that took 3.7 s)
RATE_HZ = 250 if IN_VM else 500


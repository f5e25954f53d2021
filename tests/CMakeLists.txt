# The tests by kind: unit/ (a check suite per module, and the static
# checks of the tree), cli/ (each command from outside), daemon/ (hexforced
# running: LCM, buses, faults, the service), physics/, fuzz/, vm/ (the VM
# that runs what needs vcan); lib/hftest (every Python test's helpers),
# data/ (goldens, mutants). Unit tests: one check suite per module.
function(hexforce_test name)
  add_executable(${name} unit/${name}.c ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit ${PROJECT_SOURCE_DIR}/bench)
  target_link_libraries(${name} PRIVATE hexforce_control hexforce_config hexforce_crawl
                        hexforce_drivers PkgConfig::CHECK)
  target_compile_definitions(${name} PRIVATE
    HEXFORCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  # check forks each test; CK_DEFAULT_TIMEOUT bounds one test. Under a
  # cross build's emulator (qemu-user: some ten times slower, and at the
  # lowest priority beside other jobs) the hang guard is stretched to match.
  if(CMAKE_CROSSCOMPILING)
    set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT 3000)
  else()
    set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT 300)
  endif()
endfunction()

hexforce_test(test_kinematics ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
hexforce_test(test_qp ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
hexforce_test(test_reduced ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
hexforce_test(test_fdist ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
hexforce_test(test_certificate ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
hexforce_test(test_friction_cone)
hexforce_test(test_gait_latch)
hexforce_test(test_cli)
target_link_libraries(test_cli PRIVATE hexforce_cli)
hexforce_test(test_normals)
hexforce_test(test_config)
target_compile_definitions(test_config PRIVATE HEXFORCE_TEST_BUILD_DIR="${CMAKE_BINARY_DIR}")
hexforce_test(test_drivers ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
hexforce_test(test_can_transport)
hexforce_test(test_robstride)
hexforce_test(test_damiao)
hexforce_test(test_drive_emu)
target_link_libraries(test_drive_emu PRIVATE hexforce_world)
hexforce_test(test_answer_file)
target_link_libraries(test_answer_file PRIVATE hexforce_replay)
hexforce_test(test_play_record)
target_link_libraries(test_play_record PRIVATE hexforce_replay)
hexforce_test(test_paper_crawl)
hexforce_test(test_physics_link ${PROJECT_SOURCE_DIR}/sim_replay/sim/physics_link.c)
hexforce_test(test_sim_plan)
target_link_libraries(test_sim_plan PRIVATE hexforce_sim_plan)
# label faults on every test that injects faults (ctest -L faults): this
# one's socketpair transport, test_faults, test_daemon_vcan, test_integration
set_tests_properties(test_can_transport PROPERTIES LABELS "unit;faults")
hexforce_test(test_fault_eval)
target_link_libraries(test_fault_eval PRIVATE hexforce_daemon_core)
hexforce_test(test_controller)
target_link_libraries(test_controller PRIVATE hexforce_daemon)
hexforce_test(test_lcm_marshal)
target_link_libraries(test_lcm_marshal PRIVATE hexforce_daemon)
hexforce_test(test_spsc_ring)
target_link_libraries(test_spsc_ring PRIVATE hexforce_daemon)
hexforce_test(test_publisher)
target_link_libraries(test_publisher PRIVATE hexforce_daemon)
hexforce_test(test_state_file)
target_link_libraries(test_state_file PRIVATE hexforce_daemon)
hexforce_test(test_lcmtypes)
target_link_libraries(test_lcmtypes PRIVATE hexforce_lcmtypes)
# Real virtual CAN interfaces: label vcan, run by scripts/test natively or
# in tests/vm/run-in-vm; excluded from the plain ctest run (-LE vcan).
hexforce_test(test_vcan)
set_tests_properties(test_vcan PROPERTIES LABELS vcan)

# The allocation counter replaces malloc, which the sanitizers also do.
if(NOT HEXFORCE_SANITIZE)
  hexforce_test(test_noalloc ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
  target_link_libraries(test_noalloc PRIVATE hexforce_daemon)
endif()

# The daemon's core does no I/O (no sockets, files, libsystemd, libcrypto, LCM).
add_test(NAME test_core_symbols
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/unit/check_core_symbols.sh
          $<TARGET_FILE:hexforce_daemon_core> $<TARGET_FILE:hexforce_daemon>)
set_tests_properties(test_core_symbols PROPERTIES LABELS unit)
# Every include within its layer (docs/design.md's table), a protocol's
# frames and driver names only in drivers/; with its negative controls.
add_test(NAME test_layers
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/unit/check_layers.py ${PROJECT_SOURCE_DIR})
set_tests_properties(test_layers PROPERTIES LABELS unit)
add_test(NAME test_solve_cli
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_solve_cli.py
                 $<TARGET_FILE:hexforce-solve> ${PROJECT_SOURCE_DIR}/config)
add_test(NAME test_crawl_cli
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_crawl_cli.py
                 $<TARGET_FILE:hexforce-crawl> ${PROJECT_SOURCE_DIR}/config)
add_test(NAME test_motor_cli
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_motor_cli.py
                 $<TARGET_FILE:hexforce-motor> ${PROJECT_SOURCE_DIR}/config)
add_test(NAME test_dbc
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_dbc.py
                 $<TARGET_FILE:hexforce-motor> ${PROJECT_SOURCE_DIR}/config
                 ${CMAKE_BINARY_DIR}/hexforce-mit-ak80-9.dbc ${CMAKE_BINARY_DIR}
                 ${CMAKE_BINARY_DIR}/hexforce-cia402.dbc ${PROJECT_SOURCE_DIR})
# (a build without hexforce-spy, HEXFORCE_SPY=OFF, is told so: those tests
# then check that neither the jar nor the spy nor its package is made)
set(hexforce_spy_arg)
if(NOT HEXFORCE_SPY)
  set(hexforce_spy_arg --no-spy)
endif()
add_test(NAME test_lcm_languages
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_lcm_languages.py
                 $<TARGET_FILE:test_lcmtypes> ${CMAKE_BINARY_DIR} ${hexforce_spy_arg})
add_test(NAME test_option_forms
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_option_forms.py
                 ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${hexforce_spy_arg})
add_test(NAME test_monitor_view
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_monitor_view.py
                 ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_solve_cli test_crawl_cli test_motor_cli test_dbc test_lcm_languages test_option_forms
                     test_monitor_view PROPERTIES LABELS cli TIMEOUT 300)
add_test(NAME test_motor_vcan
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_motor_cli.py
                 $<TARGET_FILE:hexforce-motor> ${PROJECT_SOURCE_DIR}/config --vcan)
set_tests_properties(test_motor_vcan PROPERTIES LABELS vcan TIMEOUT 300)

# hexforced end to end: LCM udpm in a network namespace of the test's own,
# frames judged from the candump log of --dry-run (label daemon), or of real
# vcan interfaces (label vcan: natively or in tests/vm).
add_test(NAME test_daemon
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_daemon.py
                 $<TARGET_FILE:hexforced> ${PROJECT_SOURCE_DIR}/config ${CMAKE_BINARY_DIR})
set_tests_properties(test_daemon PROPERTIES LABELS daemon TIMEOUT 300)
# the docs' crawl figures drawn from a run that skipped no state
add_test(NAME test_figures
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_figures.py
                 ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_figures PROPERTIES LABELS daemon TIMEOUT 300)
# (the packaging once, in the plain build: cpack and lintian have nothing to
# find in a sanitizer build)
if(NOT HEXFORCE_SANITIZE)
  add_test(NAME test_install
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_install.py ${CMAKE_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR} ${hexforce_spy_arg})
  set_tests_properties(test_install PROPERTIES LABELS cli TIMEOUT 300 COST 5000)
  # the robot's package alone on a fresh Debian 12 (mmdebstrap): no Java,
  # the daemon and the operator tools run (label fresh: root, the archive)
  add_test(NAME test_fresh_install
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_fresh_install.py ${CMAKE_BINARY_DIR})
  set_tests_properties(test_fresh_install PROPERTIES LABELS fresh TIMEOUT 1800)
  # a Release build's binaries carry the debug information of its -dbgsym
  # (a build of its own: its own time limit)
  add_test(NAME test_release_debuginfo
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_release_debuginfo.py
                   ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_release_debuginfo PROPERTIES LABELS cli TIMEOUT 1200)
  # the .deb installed, started, upgraded and removed under systemd: always
  # in tests/vm (--systemd), whose root is an overlay, never on this machine
  add_test(NAME test_service
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_service.py ${CMAKE_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_service PROPERTIES LABELS service TIMEOUT 1200 RUN_SERIAL TRUE)
endif()
add_test(NAME test_hexforced_cli
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_hexforced_cli.py
                 $<TARGET_FILE:hexforced> ${PROJECT_SOURCE_DIR}/config)
set_tests_properties(test_hexforced_cli PROPERTIES LABELS cli TIMEOUT 300)
# the daemon's keys as docs/daemon.md and hexforced.yaml(5) document them,
# against the one key table (config/daemon_settings.c) and --print-config
add_test(NAME test_key_docs
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_key_docs.py
                 $<TARGET_FILE:hexforced> ${PROJECT_SOURCE_DIR})
set_tests_properties(test_key_docs PROPERTIES LABELS cli TIMEOUT 60)
# the daemon's configuration for the physics runs (sim_replay/sim/sim-robot-config)
add_test(NAME test_sim_robot_config
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_sim_robot_config.py
                 $<TARGET_FILE:hexforced> ${PROJECT_SOURCE_DIR})
set_tests_properties(test_sim_robot_config PROPERTIES LABELS cli TIMEOUT 60)
add_test(NAME test_operator_cli
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_operator_cli.py
                 ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}/config)
set_tests_properties(test_operator_cli PROPERTIES LABELS cli TIMEOUT 300)
# confirmations that mean what they say: SIGKILL at the confirmation of a
# recorded e-stop and of a counter (100 trials each, and their negative
# controls), 300 refusals through hexforce-command beside two hogs; fewer
# under the sanitizers (their code paths, not the count again)
if(HEXFORCE_SANITIZE)
  set(confirmation_trials 10 10)
else()
  set(confirmation_trials 100 100)
endif()
add_test(NAME test_confirmations
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_confirmations.py
                 ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}/config ${confirmation_trials})
set_tests_properties(test_confirmations PROPERTIES LABELS "cli;faults" TIMEOUT 1200 COST 4000)
add_test(NAME test_daemon_vcan
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_daemon.py
                 $<TARGET_FILE:hexforced> ${PROJECT_SOURCE_DIR}/config ${CMAKE_BINARY_DIR} --vcan)
# label realtime: judged against the clock, at loop rate; too slow under
# the sanitizers in the TCG guest, where scripts/test runs only the rest
set_tests_properties(test_daemon_vcan PROPERTIES LABELS "vcan;realtime;faults" TIMEOUT 600)
# sim_replay: the golden crawl (offline through the controller, gpsd style)
add_test(NAME test_replay_golden
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_replay_golden.py
                 ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_replay_golden PROPERTIES LABELS cli TIMEOUT 300)
# The crawl and its faults through hexforced on vcan (label integration: run
# natively where vcan exists, else in tests/vm, by scripts/test).
add_test(NAME test_integration
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_integration.py
                 ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_integration PROPERTIES LABELS "integration;realtime;faults" TIMEOUT 900)
# The closed loop in physics (MuJoCo): natively through hexforced --dry-run
# (label closed-loop, in the fast suite), and on vcan (label physics: run
# natively where vcan exists, else in tests/vm, by scripts/test).
# (the sanitizer build runs the stand and its negative control only: the
# same code, without every scenario again)
if(HEXFORCE_SANITIZE)
  set(physics_pipe_mode dry-run-quick)
else()
  set(physics_pipe_mode dry-run)
endif()
# (only with hexforce-sim: HEXFORCE_SIM, MuJoCo found; scripts/test's main
# builds have it, its HEXFORCE_SIM=OFF build proves the rest needs it not)
if(HEXFORCE_WITH_SIM)
  add_test(NAME test_physics_pipe
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/physics/test_physics.py
                   ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${physics_pipe_mode})
  set_tests_properties(test_physics_pipe PROPERTIES LABELS closed-loop TIMEOUT 600 COST 9000)
  add_test(NAME test_physics_vcan
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/physics/test_physics.py
                   ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR} vcan)
  set_tests_properties(test_physics_vcan PROPERTIES LABELS physics TIMEOUT 1800)
endif()
# The replay run under valgrind memcheck (not beside ASan, which owns malloc).
if(NOT HEXFORCE_SANITIZE)
  add_test(NAME test_valgrind
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_valgrind.py
                   ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_valgrind PROPERTIES LABELS memcheck TIMEOUT 600)
endif()

# Fuzz targets (tests/fuzz/fuzz_targets.c), built here with a main that
# replays their seed corpora: a regression run in both builds (label fuzz).
# tests/fuzz/run-campaign builds them with clang's libFuzzer for a campaign.
set(HEXFORCE_FUZZ_TARGETS problem_json config candump feedback body_state)
set(fuzz_index 0)
foreach(t ${HEXFORCE_FUZZ_TARGETS})
  math(EXPR fuzz_index "${fuzz_index} + 1")
  add_executable(fuzz_${t} fuzz/fuzz_targets.c fuzz/fuzz_replay.c)
  target_compile_definitions(fuzz_${t} PRIVATE FUZZ_TARGET=${fuzz_index}
                             HEXFORCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(fuzz_${t} PRIVATE hexforce_problem_json hexforce_config hexforce_daemon)
  add_test(NAME fuzz_${t}_corpus COMMAND fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${t})
  set_tests_properties(fuzz_${t}_corpus PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
# Fault injection over LCM in a network namespace (label faults).
add_test(NAME test_faults
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_faults.py
                 $<TARGET_FILE:hexforced> ${PROJECT_SOURCE_DIR}/config ${CMAKE_BINARY_DIR})
set_tests_properties(test_faults PROPERTIES LABELS faults TIMEOUT 600 COST 4000)
# A short soak (90 s at 1 kHz): RSS growth <= 64 KiB, no descriptor growth.
if(NOT HEXFORCE_SANITIZE)
  add_test(NAME test_soak_short
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/bench/soak.py ${CMAKE_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR}/config/paper-hexapod-ak80.yaml --minutes 1.5 --every 15
                   --max-rss-growth 64)
  # COST: started first, so that its 90 s overlap the other tests (last, as
  # a fresh build would order it, it ran alone for most of them)
  set_tests_properties(test_soak_short PROPERTIES LABELS soak TIMEOUT 600 COST 10000)
endif()

# The QP's friction against an independent conic solver (Clarabel, PyPI,
# in build/reference-venv from scripts/deps): >= 10,000 problems at the edges of
# friction, and the fixed pyramid as its negative control.
add_executable(cone_problems reference/cone_problems.c ${PROJECT_SOURCE_DIR}/bench/problem_gen.c)
target_include_directories(cone_problems PRIVATE ${PROJECT_SOURCE_DIR}/bench)
target_link_libraries(cone_problems PRIVATE hexforce_control hexforce_config hexforce_cli)
add_test(NAME test_cone_reference
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reference/cone-reference $<TARGET_FILE:cone_problems>
                 ${PROJECT_SOURCE_DIR}/build/reference-venv/bin/python ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/cone-reference)
set_tests_properties(test_cone_reference PROPERTIES LABELS reference TIMEOUT 300)

# Properties of every answer over problems Hypothesis draws (python3-hypothesis,
# Debian's, seen through build/reference-venv's system site packages; Clarabel
# as the independent judge): certificates, limits, no NaN, statuses; with
# negative controls it must reject.
add_test(NAME test_solver_properties
         COMMAND ${PROJECT_SOURCE_DIR}/build/reference-venv/bin/python
                 ${CMAKE_CURRENT_SOURCE_DIR}/property/test_solver_properties.py $<TARGET_FILE:hexforce-solve>
                 ${PROJECT_SOURCE_DIR}/config/paper-hexapod-ak80.yaml --examples 300)
set_tests_properties(test_solver_properties PROPERTIES LABELS property TIMEOUT 300)

cmake_minimum_required(VERSION 3.18)
project(hexforce VERSION 0.1.0 LANGUAGES C CXX)

# C11 everywhere; C++17 only for the Eigen shim in control/.
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(HEXFORCE_WERROR "Treat warnings as errors (on in CI)" OFF)
option(HEXFORCE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

add_compile_options(-Wall -Wextra -Wshadow -Wpointer-arith -Wformat=2 -Wundef
                    $<$<COMPILE_LANGUAGE:C>:-Wstrict-prototypes>
                    $<$<COMPILE_LANGUAGE:C>:-Wmissing-prototypes>)
if(HEXFORCE_WERROR)
  add_compile_options(-Werror)
endif()
if(HEXFORCE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  # GCC 12 reports false stringop-overflow errors on array parameters under
  # ASan instrumentation; the plain build keeps the warning.
  add_compile_options(-Wno-stringop-overflow)
endif()
# POSIX interfaces (clock_gettime, getline) without GNU extensions.
add_compile_definitions(_POSIX_C_SOURCE=200809L)
# Optimise release code for speed, but keep IEEE semantics (no -ffast-math):
# NaN checks must stay meaningful.
string(APPEND CMAKE_C_FLAGS_RELWITHDEBINFO " -O2")
string(APPEND CMAKE_CXX_FLAGS_RELWITHDEBINFO " -O2")

find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# control/: pure math, no I/O. The QP solver is C++/Eigen behind an extern "C"
# header; everything else is C.
add_library(hexforce_control STATIC
  control/robot.c
  control/kinematics.c
  control/reduced.c
  control/fdist.c
  control/qp_solver.cpp)
target_include_directories(hexforce_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hexforce_control PRIVATE Eigen3::Eigen PUBLIC m)
# The shim must not throw across the C boundary, and needs no RTTI.
target_compile_options(hexforce_control PRIVATE
  $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions -fno-rtti>)

# config/: the robot model from YAML (file I/O lives here, not in control/).
add_library(hexforce_config STATIC config/robot_config.c)
target_link_libraries(hexforce_config PUBLIC hexforce_control hexforce_drivers PRIVATE PkgConfig::YAML)
target_compile_definitions(hexforce_config PRIVATE
  HEXFORCE_DEFAULT_ROBOT="${CMAKE_CURRENT_SOURCE_DIR}/config/paper-hexapod.yaml")

# tools/: hexforce-solve, the offline JSON Lines solver.
add_library(hexforce_problem_json STATIC tools/problem_json.c)
target_link_libraries(hexforce_problem_json PUBLIC hexforce_control PkgConfig::JANSSON)
add_executable(hexforce-solve tools/hexforce_solve.c)
target_link_libraries(hexforce-solve PRIVATE hexforce_problem_json hexforce_config)
target_compile_definitions(hexforce-solve PRIVATE HEXFORCE_VERSION="${PROJECT_VERSION}")

# drivers/: motor protocols (method tables), candump log lines, bus budget,
# and the SocketCAN transport.
add_library(hexforce_drivers STATIC
  drivers/motor.c
  drivers/driver_mit.c
  drivers/driver_cia402.c
  drivers/candump.c
  drivers/bus_budget.c
  drivers/joint_map.c
  drivers/can_transport.c)
target_include_directories(hexforce_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hexforce_drivers PUBLIC m)

# sim_replay/: the paper's crawl scenario and the offline crawl tool.
add_library(hexforce_crawl STATIC sim_replay/paper_crawl.c)
target_link_libraries(hexforce_crawl PUBLIC hexforce_control)
add_executable(hexforce-crawl sim_replay/hexforce_crawl.c)
target_link_libraries(hexforce-crawl PRIVATE hexforce_crawl hexforce_config)

# tools/: hexforce-motor, the motor bring-up tool.
add_executable(hexforce-motor tools/hexforce_motor.c)
target_link_libraries(hexforce-motor PRIVATE hexforce_config hexforce_drivers)

# The DBC of the MIT frames (AK80-9 ranges, motor ids 1-18, replies on 0),
# generated, not committed.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/hexforce-mit-ak80-9.dbc
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/mit_dbc.py
          --out ${CMAKE_BINARY_DIR}/hexforce-mit-ak80-9.dbc --ids 1-18 --master 0
  DEPENDS tools/mit_dbc.py)
add_custom_target(dbc ALL DEPENDS ${CMAKE_BINARY_DIR}/hexforce-mit-ak80-9.dbc)

# bench/: a target, not a test. `cmake --build build --target bench` runs it.
add_executable(hexforce-bench bench/bench_fdist.c bench/problem_gen.c)
target_include_directories(hexforce-bench PRIVATE bench)
target_link_libraries(hexforce-bench PRIVATE hexforce_control hexforce_config)
add_executable(hexforce-bench-can bench/bench_can.c)
target_include_directories(hexforce-bench-can PRIVATE bench)
target_link_libraries(hexforce-bench-can PRIVATE hexforce_drivers)
add_custom_target(bench
  COMMAND hexforce-bench-can
  COMMAND hexforce-bench --robot ${CMAKE_CURRENT_SOURCE_DIR}/config/paper-hexapod-ak80.yaml
          --json ${CMAKE_BINARY_DIR}/bench-results.json
          --dump ${CMAKE_BINARY_DIR}/bench-problems
  DEPENDS hexforce-bench hexforce-bench-can USES_TERMINAL)

enable_testing()
add_subdirectory(tests)

# A planner's build against the installed hexforce (tests/cli/test_install.py).
cmake_minimum_required(VERSION 3.18)
project(planner C)
find_package(hexforce 0.1 REQUIRED)
add_executable(planner planner.c)
target_link_libraries(planner PRIVATE hexforce::hexforce)

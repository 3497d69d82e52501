# Tests against the real Linux kernel (issue 11), label "vm". vm.image builds
# the guest (build-guest.sh: Debian's kernel, cached in this build tree, and
# the binaries below); each vm.<Group> boots it once and runs the guest tests
# of that group (run-guest.sh). They run alone: the guest takes both CPUs.
# imufuse_vm_tests only makes sense inside the guest, so it is no ctest test
# of its own here.
file(GLOB IMUFUSE_VM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/guest/*.cpp)
list(FILTER IMUFUSE_VM_TESTS EXCLUDE REGEX ".*_main\\.cpp$")
add_executable(imufuse_vm_tests ${IMUFUSE_VM_TESTS})
target_link_libraries(imufuse_vm_tests PRIVATE imufuse_drivers imufuse_config imufuse_test_support imufuse_codec
                      GTest::gtest_main)
target_include_directories(imufuse_vm_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/guest)
imufuse_warnings(imufuse_vm_tests)

# The wire-level MPU slaves on gpio-sim lines, as a program of its own so that
# the daemon's gpio backend can be run against it.
add_executable(imufuse_vm_wire_slave ${CMAKE_CURRENT_SOURCE_DIR}/guest/wire_slave_main.cpp
               ${CMAKE_CURRENT_SOURCE_DIR}/guest/gpio_sim_wire_slave.cpp ${CMAKE_CURRENT_SOURCE_DIR}/guest/gpio_sim_chip.cpp)
target_link_libraries(imufuse_vm_wire_slave PRIVATE imufuse_drivers)
target_include_directories(imufuse_vm_wire_slave PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/guest)
imufuse_warnings(imufuse_vm_wire_slave)

set(IMUFUSE_VM_CACHE ${CMAKE_CURRENT_BINARY_DIR}/cache)
set(IMUFUSE_VM_BINARIES $<TARGET_FILE:imufuse_vm_tests> $<TARGET_FILE:imufuse_vm_wire_slave>
    $<TARGET_FILE:imufused> $<TARGET_FILE:imufuse>)

add_test(NAME vm.image
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/build-guest.sh ${IMUFUSE_VM_CACHE} ${IMUFUSE_VM_BINARIES})
set_tests_properties(vm.image PROPERTIES LABELS vm FIXTURES_SETUP vm_guest TIMEOUT 600 SKIP_RETURN_CODE 77)

# One boot per group of guest tests (the gtest suite names).
set(IMUFUSE_VM_GROUPS Guest GpiodPort BitBang I2cDev Daemon IioMirror)
foreach(group IN LISTS IMUFUSE_VM_GROUPS)
  add_test(NAME vm.${group}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run-guest.sh ${IMUFUSE_VM_CACHE}/guest "${group}.*" 170)
  set_tests_properties(vm.${group} PROPERTIES LABELS vm FIXTURES_REQUIRED vm_guest RUN_SERIAL TRUE
                       TIMEOUT 180 SKIP_RETURN_CODE 77)
endforeach()

# The runner itself: a kernel panic and a hang fail a run.
add_test(NAME vm.harness COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check-harness.sh ${IMUFUSE_VM_CACHE}/guest)
set_tests_properties(vm.harness PROPERTIES LABELS vm FIXTURES_REQUIRED vm_guest RUN_SERIAL TRUE
                     TIMEOUT 120 SKIP_RETURN_CODE 77)

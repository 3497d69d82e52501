# Driver tests. Two binaries so the unit tests build without the imufuse tool:
#   imufuse_driver_tests  engine on the wire model, driver on the register
#                         model, /dev/i2c-N backend on an ioctl-level fake;
#   imufuse_probe_tests   runs `imufuse probe` and decodes its VCD with sigrok-cli.
file(GLOB IMUFUSE_DRIVER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(imufuse_driver_tests ${IMUFUSE_DRIVER_TESTS})
# With the firmware's FIO line port, against a fake register block, and its
# loop on the simulator: host builds of the firmware's portable parts.
target_link_libraries(imufuse_driver_tests PRIVATE imufuse_drivers imufuse_firmware_host GTest::gtest_main)
# test_driver_source.cpp: the daemon's hardware-backed acquisition source on
# sim-wire. It comes from imufused_core when the daemon defines that target,
# else its two source files are built in here with the config it needs. The
# unit tests' counting operator new proves the read cycle does not allocate.
if(EXISTS ${PROJECT_SOURCE_DIR}/daemon/imufused/driver_source.cpp)
  if(TARGET imufused_core)
    target_link_libraries(imufuse_driver_tests PRIVATE imufused_core)
  else()
    target_sources(imufuse_driver_tests PRIVATE ${PROJECT_SOURCE_DIR}/daemon/imufused/driver_source.cpp
                   ${PROJECT_SOURCE_DIR}/daemon/imufused/log.cpp ${PROJECT_SOURCE_DIR}/daemon/imufused/sensor_info.cpp)
    target_link_libraries(imufuse_driver_tests PRIVATE imufuse_hardware)
  endif()
  target_include_directories(imufuse_driver_tests PRIVATE ${PROJECT_SOURCE_DIR}/daemon/imufused
                             ${PROJECT_SOURCE_DIR}/tests/support)
  target_sources(imufuse_driver_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/alloc_counter.cpp)
endif()
imufuse_warnings(imufuse_driver_tests)
gtest_discover_tests(imufuse_driver_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS drivers)

file(GLOB IMUFUSE_PROBE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/probe_*.cpp)
# probe_matches_daemon_test.cpp runs the daemon's DriverSource beside probe.
if(NOT TARGET imufused_core)
  list(FILTER IMUFUSE_PROBE_TESTS EXCLUDE REGEX ".*probe_matches_daemon_test\\.cpp$")
endif()
if(IMUFUSE_PROBE_TESTS)
  add_executable(imufuse_probe_tests ${IMUFUSE_PROBE_TESTS})
  target_link_libraries(imufuse_probe_tests PRIVATE GTest::gtest_main)
  if(TARGET imufused_core)
    target_link_libraries(imufuse_probe_tests PRIVATE imufused_core)
  endif()
  target_compile_definitions(imufuse_probe_tests PRIVATE IMUFUSE_BIN="$<TARGET_FILE:imufuse>")
  add_dependencies(imufuse_probe_tests imufuse)
  imufuse_warnings(imufuse_probe_tests)
  gtest_discover_tests(imufuse_probe_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS drivers)
endif()

# The DDS publisher's tests (label dds): its messages field by field, and the
# daemon's topics read by two independent DDS implementations, Cyclone DDS
# (the daemon's own) and eProsima Fast DDS (when Debian's libfastrtps-dev and
# fastddsgen are there), all on the loopback (cyclonedds-loopback.xml).
add_executable(imufuse_cyclone_listener cyclone_listener.cpp)
target_link_libraries(imufuse_cyclone_listener PRIVATE imufuse_ros_types Boost::program_options)
imufuse_warnings(imufuse_cyclone_listener)

include(${CMAKE_CURRENT_SOURCE_DIR}/fastdds.cmake OPTIONAL)

add_executable(imufuse_dds_tests test_ros_messages.cpp test_dds_topics.cpp listener_process.cpp)
target_link_libraries(imufuse_dds_tests PRIVATE imufuse_dds imufuse_test_support GTest::gtest_main)
target_include_directories(imufuse_dds_tests PRIVATE ${PROJECT_SOURCE_DIR}/daemon/imufused)
set(IMUFUSE_DDS_TEST_BINS IMUFUSED_BIN="$<TARGET_FILE:imufused>"
    CYCLONE_LISTENER_BIN="$<TARGET_FILE:imufuse_cyclone_listener>"
    IMUFUSE_DDS_LOOPBACK_XML="${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds-loopback.xml")
add_dependencies(imufuse_dds_tests imufused imufuse_cyclone_listener)
if(TARGET imufuse_fastdds_listener)
  list(APPEND IMUFUSE_DDS_TEST_BINS FASTDDS_LISTENER_BIN="$<TARGET_FILE:imufuse_fastdds_listener>")
  add_dependencies(imufuse_dds_tests imufuse_fastdds_listener)
endif()
target_compile_definitions(imufuse_dds_tests PRIVATE ${IMUFUSE_DDS_TEST_BINS})
imufuse_warnings(imufuse_dds_tests)
# A test that cannot run here (no Fast DDS) is reported skipped, not passed.
gtest_discover_tests(imufuse_dds_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dds TIMEOUT 60
                     SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# The soak (issue 12): the real imufused at 1 kHz on the sim backend, 16
# clients (fast, slow, reconnecting) and injected sensor faults. ctest runs the
# 3-minute variant alone (label soak; tests/run-all.sh keeps it out of the
# parallel step); `imufuse_soak --seconds 3600` is the hour the README reports.
# VmRSS and the load average come from report_daemon's /proc readers, built in
# here too, so that the soak does not need IMUFUSE_BUILD_BENCHMARKS.
find_package(Threads REQUIRED)
set(IMUFUSE_REPORT_DAEMON_DIR ${PROJECT_SOURCE_DIR}/tests/bench/report_daemon)
add_executable(imufuse_soak soak_main.cpp soak_clients.cpp
               ${IMUFUSE_REPORT_DAEMON_DIR}/proc_stats.cpp ${IMUFUSE_REPORT_DAEMON_DIR}/report_util.cpp)
target_include_directories(imufuse_soak PRIVATE ${IMUFUSE_REPORT_DAEMON_DIR})
target_link_libraries(imufuse_soak PRIVATE imufuse_test_support imufuse_codec Threads::Threads)
target_compile_definitions(imufuse_soak PRIVATE IMUFUSED_BIN="$<TARGET_FILE:imufused>")
add_dependencies(imufuse_soak imufused)
imufuse_warnings(imufuse_soak)

add_test(NAME soak COMMAND imufuse_soak --seconds 180)
set_tests_properties(soak PROPERTIES LABELS soak TIMEOUT 420 RUN_SERIAL TRUE)

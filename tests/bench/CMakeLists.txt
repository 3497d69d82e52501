find_package(benchmark REQUIRED)
find_package(nlohmann_json REQUIRED)
# One benchmark program per bench_<name>.cpp.
file(GLOB IMUFUSE_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${IMUFUSE_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE imufuse_test_support imufuse_tools benchmark::benchmark)
  imufuse_warnings(${name})
endforeach()

# Reports: plain programs that print measured figures (statistics, not timings).
file(GLOB IMUFUSE_REPORTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/report_*.cpp)
foreach(src ${IMUFUSE_REPORTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE imufuse_test_support nlohmann_json::nlohmann_json)
  imufuse_warnings(${name})
endforeach()

# report_daemon's parts live in report_daemon/, out of the report_*.cpp glob
# above, so that they build into it and not as reports of their own.
if(TARGET report_daemon)
  target_sources(report_daemon PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/child_process.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/options.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/proc_stats.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/report_util.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/stream_clients.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/syscall_count.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/wakeup_floor.cpp)
  target_include_directories(report_daemon PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon)
  # The DDS publisher's runs, with the test suite's Cyclone DDS subscriber.
  if(TARGET imufuse_cyclone_listener)
    target_sources(report_daemon PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/dds_runs.cpp
                                         ${PROJECT_SOURCE_DIR}/tests/dds/listener_process.cpp)
    target_include_directories(report_daemon PRIVATE ${PROJECT_SOURCE_DIR}/tests/dds)
    target_compile_definitions(report_daemon PRIVATE
      CYCLONE_LISTENER_BIN="$<TARGET_FILE:imufuse_cyclone_listener>"
      IMUFUSE_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
    add_dependencies(report_daemon imufuse_cyclone_listener)
  else()
    target_sources(report_daemon PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/report_daemon/dds_runs_absent.cpp)
  endif()
endif()

# report_daemon runs the real daemon binary, and the wake-up floor beside it.
if(TARGET report_daemon AND TARGET imufused)
  target_compile_definitions(report_daemon PRIVATE IMUFUSED_BIN="$<TARGET_FILE:imufused>")
  add_dependencies(report_daemon imufused)
endif()
if(TARGET report_daemon AND TARGET report_wakeup_floor)
  target_compile_definitions(report_daemon PRIVATE WAKEUP_FLOOR_BIN="$<TARGET_FILE:report_wakeup_floor>")
  add_dependencies(report_daemon report_wakeup_floor)
endif()

# report_allan_io times the real imufuse binary against wc -l.
if(TARGET report_allan_io AND TARGET imufuse)
  target_compile_definitions(report_allan_io PRIVATE IMUFUSE_BIN="$<TARGET_FILE:imufuse>")
  add_dependencies(report_allan_io imufuse)
endif()

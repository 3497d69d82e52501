# Codecs: pure functions over bytes, shared by the tools and the daemon, and
# column_reader, which maps a file and parses it on several threads.
find_package(Threads REQUIRED)
file(GLOB IMUFUSE_CODEC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/codec/*.cpp)
add_library(imufuse_codec STATIC ${IMUFUSE_CODEC_SOURCES})
target_include_directories(imufuse_codec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/codec)
imufuse_warnings(imufuse_codec)
# The socket protocol codec: the installed C header and nlohmann-json.
find_package(nlohmann_json REQUIRED)
target_include_directories(imufuse_codec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(imufuse_codec PUBLIC nlohmann_json::nlohmann_json imufuse_fusion Threads::Threads)

# imufused.conf parsing (toml++), shared by the daemon and `imufuse fuse --config`.
find_package(tomlplusplus REQUIRED)
file(GLOB IMUFUSE_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/config/*.cpp)
add_library(imufuse_config STATIC ${IMUFUSE_CONFIG_SOURCES})
target_include_directories(imufuse_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/config)
# imufuse_drivers for the MPU's facts the acquisition checks go by (header-only use).
target_link_libraries(imufuse_config PUBLIC imufuse_fusion imufuse_codec imufuse_drivers tomlplusplus::tomlplusplus)
imufuse_warnings(imufuse_config)

# The buses a sensor array runs on, opened from imufused.conf, and the words
# for a sensor that did not come up: shared by the daemon and `imufuse probe`.
file(GLOB IMUFUSE_HARDWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hardware/*.cpp)
add_library(imufuse_hardware STATIC ${IMUFUSE_HARDWARE_SOURCES})
target_include_directories(imufuse_hardware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/hardware)
target_link_libraries(imufuse_hardware PUBLIC imufuse_config imufuse_drivers)
imufuse_warnings(imufuse_hardware)

# The imufuse command-line tool: one cmd_<name>.cpp per subcommand.
# Everything but main goes into a library so tests can call the commands in-process.
file(GLOB IMUFUSE_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
list(FILTER IMUFUSE_TOOL_SOURCES EXCLUDE REGEX ".*/imufuse_main\\.cpp$")
add_library(imufuse_tools STATIC ${IMUFUSE_TOOL_SOURCES})
target_include_directories(imufuse_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(imufuse_tools PUBLIC imufuse_fusion imufuse_codec imufuse_config imufuse_hardware
                      Boost::program_options PkgConfig::FREETYPE PkgConfig::LIBPNG tomlplusplus::tomlplusplus)
imufuse_warnings(imufuse_tools)

add_executable(imufuse tools/imufuse_main.cpp)
target_link_libraries(imufuse PRIVATE imufuse_tools)
imufuse_warnings(imufuse)
target_compile_definitions(imufuse PRIVATE IMUFUSE_VERSION="${PROJECT_VERSION}")
install(TARGETS imufuse RUNTIME DESTINATION bin)

# The ROS 2 publisher (daemon/dds, README "ROS 2"): built on Cyclone DDS when
# it is found (IMUFUSE_DDS=AUTO), required with ON, left out with OFF. Without
# it, imufuse_dds is the factory that refuses [dds] enabled.
set(IMUFUSE_DDS AUTO CACHE STRING "The DDS publisher for ROS 2, on Cyclone DDS: AUTO, ON or OFF")
set_property(CACHE IMUFUSE_DDS PROPERTY STRINGS AUTO ON OFF)
if(IMUFUSE_DDS STREQUAL "ON")
  find_package(CycloneDDS REQUIRED)
elseif(IMUFUSE_DDS STREQUAL "AUTO")
  find_package(CycloneDDS QUIET)
endif()
find_program(IMUFUSE_IDLC idlc)
if(CycloneDDS_FOUND AND IMUFUSE_IDLC)
  # The message types, compiled by idlc from IDL written from ROS 2's
  # definitions: final extensibility and no XTypes type information, which is
  # how ROS 2's rmw layers match them (by type name).
  file(GLOB_RECURSE IMUFUSE_ROS_IDL CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dds/idl/*.idl)
  idlc_generate(TARGET imufuse_ros_idl FILES ${IMUFUSE_ROS_IDL} BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/dds/idl
                INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/dds/idl DEFAULT_EXTENSIBILITY final NO_TYPE_INFO)
  # In a library of their own, so that the generated sources are compiled once.
  add_library(imufuse_ros_types STATIC)
  target_link_libraries(imufuse_ros_types PRIVATE imufuse_ros_idl PUBLIC CycloneDDS::ddsc)
  target_include_directories(imufuse_ros_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
  add_library(imufuse_dds STATIC dds/dds_publisher.cpp dds/ros_messages.cpp dds/realtime_stamp.cpp)
  target_link_libraries(imufuse_dds PUBLIC imufuse_ros_types)
  set(IMUFUSE_HAVE_DDS ON PARENT_SCOPE)
  message(STATUS "imufused: the DDS publisher, on Cyclone DDS ${CycloneDDS_VERSION}")
else()
  add_library(imufuse_dds STATIC dds/dds_unavailable.cpp)
  set(IMUFUSE_HAVE_DDS OFF PARENT_SCOPE)
  if(IMUFUSE_DDS STREQUAL "ON")
    message(FATAL_ERROR "IMUFUSE_DDS=ON: idlc not found (Debian: cyclonedds-tools)")
  endif()
  message(STATUS "imufused: without the DDS publisher (IMUFUSE_DDS=${IMUFUSE_DDS}; Debian: cyclonedds-dev, cyclonedds-tools)")
endif()
target_include_directories(imufuse_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/dds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/imufused)
target_link_libraries(imufuse_dds PUBLIC imufuse_codec imufuse_config imufuse_hardware imufuse_fusion)
imufuse_warnings(imufuse_dds)

# imufused: everything but main in a library, so tests can drive pieces of it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(Threads REQUIRED)
file(GLOB IMUFUSED_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/imufused/*.cpp)
list(FILTER IMUFUSED_SOURCES EXCLUDE REGEX ".*/imufused_main\\.cpp$")
add_library(imufused_core STATIC ${IMUFUSED_SOURCES})
target_include_directories(imufused_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/imufused)
target_link_libraries(imufused_core PUBLIC imufuse_fusion imufuse_codec imufuse_config imufuse_hardware
                      imufuse_dds PkgConfig::SYSTEMD Threads::Threads)
target_compile_definitions(imufused_core PRIVATE IMUFUSE_VERSION="${PROJECT_VERSION}")
imufuse_warnings(imufused_core)

add_executable(imufused imufused/imufused_main.cpp)
target_link_libraries(imufused PRIVATE imufused_core Boost::program_options)
target_compile_definitions(imufused PRIVATE IMUFUSE_VERSION="${PROJECT_VERSION}")
imufuse_warnings(imufused)
install(TARGETS imufused RUNTIME DESTINATION sbin)

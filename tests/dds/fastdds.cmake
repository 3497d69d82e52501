# imufuse_fastdds_listener: an eProsima Fast DDS reader of our IMU topic, the
# stand-in for a ROS 2 node on rmw_fastrtps. Optional: without Fast DDS or
# fastddsgen nothing is built and IMUFUSE_HAVE_FASTDDS is OFF.
#
# Include from any directory, after find_package(Boost ... program_options).
# Sets IMUFUSE_HAVE_FASTDDS in the including scope and in that directory's
# parent scope (when there is one), so both tests/ and the top level see it.

function(_imufuse_fastdds_setup)
  set(have OFF)
  set(missing "")
  # fastrtps' own config REQUIREs fastcdr: look for fastcdr first so a missing
  # fastcdr is a STATUS line here rather than a fatal error there.
  find_package(fastcdr QUIET)
  if(NOT fastcdr_FOUND)
    set(missing "fastcdr (libfastcdr-dev)")
  else()
    find_package(fastrtps QUIET)
    if(NOT fastrtps_FOUND)
      set(missing "fastrtps (libfastrtps-dev)")
    endif()
  endif()
  find_program(IMUFUSE_FASTDDSGEN fastddsgen)
  if(NOT missing AND NOT IMUFUSE_FASTDDSGEN)
    set(missing "the fastddsgen program (fastddsgen)")
  endif()
  if(missing)
    message(STATUS "imufuse_fastdds_listener not built: ${missing} not found")
    set(IMUFUSE_HAVE_FASTDDS OFF PARENT_SCOPE)
    return()
  endif()

  set(idl_dir ${PROJECT_SOURCE_DIR}/daemon/dds/idl)
  set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/fastdds_gen)
  # The closure of sensor_msgs/msg/Imu.idl's #includes.
  set(idls builtin_interfaces/msg/Time std_msgs/msg/Header geometry_msgs/msg/Vector3
           geometry_msgs/msg/Quaternion sensor_msgs/msg/Imu)
  set(idl_files "")
  foreach(idl IN LISTS idls)
    list(APPEND idl_files ${idl_dir}/${idl}.idl)
  endforeach()

  # fastddsgen 2.3 writes the code of every IDL a file #includes into the
  # same -d directory, flat, while the code it writes #includes the nested
  # headers by their IDL path ("std_msgs/msg/Header.h"). So each file gets its
  # own command and directory <gen>/<pkg>/msg; only that file's own four
  # outputs are declared and compiled, the flat copies of its includes beside
  # them are ignored (they are never on the include path). Each command
  # depends on the whole closure: cheap, and never stale. A temporary
  # directory per command keeps parallel runs of the preprocessor apart.
  set(gen_sources "")
  foreach(idl IN LISTS idls)
    get_filename_component(sub ${idl} DIRECTORY)
    get_filename_component(name ${idl} NAME)
    set(out ${gen_dir}/${sub})
    set(tmp ${gen_dir}/tmp/${sub}/${name})
    set(outputs ${out}/${name}.h ${out}/${name}.cxx
                ${out}/${name}PubSubTypes.h ${out}/${name}PubSubTypes.cxx)
    add_custom_command(
      OUTPUT ${outputs}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${out} ${tmp}
      COMMAND ${IMUFUSE_FASTDDSGEN} -replace -I ${idl_dir} -d ${out} -t ${tmp}
              ${idl_dir}/${idl}.idl
      DEPENDS ${idl_files}
      COMMENT "fastddsgen ${idl}.idl"
      VERBATIM)
    list(APPEND gen_sources ${out}/${name}.cxx ${out}/${name}PubSubTypes.cxx)
  endforeach()

  # Generated code is not ours to keep warning-free: -w here, and SYSTEM
  # includes so its headers do not warn inside the listener either.
  add_library(imufuse_fastdds_types OBJECT ${gen_sources})
  target_include_directories(imufuse_fastdds_types SYSTEM PUBLIC ${gen_dir})
  target_link_libraries(imufuse_fastdds_types PUBLIC fastrtps fastcdr)
  target_compile_options(imufuse_fastdds_types PRIVATE -w)

  # CMAKE_CURRENT_LIST_DIR: still this file, as the call is at its end.
  add_executable(imufuse_fastdds_listener ${CMAKE_CURRENT_LIST_DIR}/fastdds_imu_listener.cpp)
  target_link_libraries(imufuse_fastdds_listener PRIVATE imufuse_fastdds_types fastrtps fastcdr
                        Boost::program_options)
  target_compile_features(imufuse_fastdds_listener PRIVATE cxx_std_17)
  if(COMMAND imufuse_warnings)
    imufuse_warnings(imufuse_fastdds_listener)
  else()
    target_compile_options(imufuse_fastdds_listener PRIVATE -Wall -Wextra)
  endif()
  set(IMUFUSE_HAVE_FASTDDS ON PARENT_SCOPE)
endfunction()

_imufuse_fastdds_setup()
get_directory_property(_imufuse_fastdds_parent PARENT_DIRECTORY)
if(_imufuse_fastdds_parent)
  set(IMUFUSE_HAVE_FASTDDS ${IMUFUSE_HAVE_FASTDDS} PARENT_SCOPE)
endif()
unset(_imufuse_fastdds_parent)

# Install rules for everything of imufuse except the two programs, which
# daemon/CMakeLists.txt installs (imufuse to bin, imufused to sbin):
#   the public protocol header and its pkg-config file (libimufuse-dev),
#   the systemd units, the sysusers.d file, the udev rule, the default
#   configuration and the man pages (imufused, imufuse-tools).
# Included once from the root CMakeLists.txt. packaging/debian installs
# through these rules; docs/packaging.md describes the result.
include(GNUInstallDirs)
find_package(PkgConfig QUIET)

set(_imufuse_root ${CMAKE_CURRENT_LIST_DIR}/..)

# Where systemd and udev look. For prefix /usr the system's own directories
# (systemd.pc / udev.pc where present, so /lib/... on Debian 12); for any other
# prefix the same layout under it. The Debian rules file sets all three.
function(_imufuse_system_dir var pc_module pc_variable suffix usr_default prefix_default doc)
  if(NOT ${var})
    set(dir "")
    if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
      if(PKG_CONFIG_FOUND)
        pkg_get_variable(dir ${pc_module} ${pc_variable})
      endif()
      if(dir)
        string(APPEND dir "${suffix}")
      else()
        set(dir "${usr_default}")
      endif()
    else()
      set(dir "${CMAKE_INSTALL_PREFIX}/${prefix_default}")
    endif()
    set(${var} "${dir}" CACHE PATH "${doc}" FORCE)
  endif()
endfunction()
_imufuse_system_dir(IMUFUSE_SYSTEMD_UNITDIR systemd systemdsystemunitdir "" /usr/lib/systemd/system
                    lib/systemd/system "systemd system unit directory")
_imufuse_system_dir(IMUFUSE_SYSUSERS_DIR systemd sysusersdir "" /usr/lib/sysusers.d
                    lib/sysusers.d "sysusers.d directory")
_imufuse_system_dir(IMUFUSE_UDEV_RULESDIR udev udevdir "/rules.d" /usr/lib/udev/rules.d
                    lib/udev/rules.d "udev rules directory")
set(IMUFUSE_CONFDIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}/imufuse")

# The units name /usr/sbin/imufused and read the daemon's default config
# /etc/imufuse/imufused.conf; another prefix rewrites both.
set(_imufuse_exec "${CMAKE_INSTALL_FULL_SBINDIR}/imufused")
if(NOT IMUFUSE_CONFDIR STREQUAL "/etc/imufuse")
  string(APPEND _imufuse_exec " --config ${IMUFUSE_CONFDIR}/imufused.conf")
endif()
file(READ ${_imufuse_root}/systemd/imufused.service _imufuse_service)
string(REPLACE "ExecStart=/usr/sbin/imufused" "ExecStart=${_imufuse_exec}" _imufuse_service "${_imufuse_service}")
# systemd 253 and later (Debian 13) reload a Type=notify-reload service
# themselves: SIGHUP, then they wait for the daemon's RELOADING=1 and READY=1,
# which it sends. Older ones (Debian 12) run the unit's ExecReload. AUTO asks
# systemd.pc (package systemd-dev on Debian 13); without it, Type=notify,
# which every systemd runs.
set(IMUFUSE_NOTIFY_RELOAD AUTO CACHE STRING "Type=notify-reload in imufused.service: ON, OFF or AUTO (systemd >= 253)")
set(_imufuse_notify_reload ${IMUFUSE_NOTIFY_RELOAD})
if(_imufuse_notify_reload STREQUAL "AUTO")
  set(_imufuse_notify_reload OFF)
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(_IMUFUSE_SYSTEMD QUIET systemd)
    if(_IMUFUSE_SYSTEMD_FOUND AND _IMUFUSE_SYSTEMD_VERSION VERSION_GREATER_EQUAL 253)
      set(_imufuse_notify_reload ON)
    endif()
  endif()
endif()
if(_imufuse_notify_reload)
  string(REGEX REPLACE "\nType=notify\n" "\nType=notify-reload\n" _imufuse_service "${_imufuse_service}")
  string(REGEX REPLACE "\n# The shell's own kill:[^\n]*\nExecReload=[^\n]*\n" "\n" _imufuse_service "${_imufuse_service}")
  message(STATUS "imufused.service: Type=notify-reload (systemd ${_IMUFUSE_SYSTEMD_VERSION})")
else()
  message(STATUS "imufused.service: Type=notify with ExecReload")
endif()
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/packaging/imufused.service CONTENT "${_imufuse_service}" @ONLY)
set_property(DIRECTORY ${CMAKE_SOURCE_DIR} APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${_imufuse_root}/systemd/imufused.service)

# Client header and pkg-config file (header only, so arch-independent: share/).
install(FILES ${_imufuse_root}/daemon/include/imufuse/protocol.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/imufuse COMPONENT dev)
if(IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(IMUFUSE_PC_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
else()
  set(IMUFUSE_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
endif()
configure_file(${_imufuse_root}/packaging/imufuse.pc.in ${CMAKE_BINARY_DIR}/packaging/imufuse.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/packaging/imufuse.pc
        DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig COMPONENT dev)

# Service integration.
install(FILES ${CMAKE_BINARY_DIR}/packaging/imufused.service ${_imufuse_root}/systemd/imufused.socket
        DESTINATION ${IMUFUSE_SYSTEMD_UNITDIR} COMPONENT daemon)
install(FILES ${_imufuse_root}/systemd/imufused.sysusers
        DESTINATION ${IMUFUSE_SYSUSERS_DIR} RENAME imufused.conf COMPONENT daemon)
install(FILES ${_imufuse_root}/systemd/60-imufuse.rules
        DESTINATION ${IMUFUSE_UDEV_RULESDIR} COMPONENT daemon)
install(FILES ${_imufuse_root}/etc/imufused.conf
        DESTINATION ${IMUFUSE_CONFDIR} COMPONENT daemon)

# Man pages: hand-written roff, one source each (docs/man/).
install(FILES ${_imufuse_root}/docs/man/imufused.8
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man8 COMPONENT daemon)
install(FILES ${_imufuse_root}/docs/man/imufused.conf.5
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man5 COMPONENT daemon)
install(FILES ${_imufuse_root}/docs/man/imufuse.1
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT tools)

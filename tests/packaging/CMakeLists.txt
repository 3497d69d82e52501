# Packaging tests (SPEC §6, issue 5), label "packaging":
#   packaging.units.verify     systemd-analyze verify --man=no on both units
#   packaging.units.security   the unit's directives; systemd-analyze security exposure <= 2.0
#   packaging.config_template  etc/imufused.conf and its examples against the real parser,
#                              every key documented, exit 78 without hardware
#   packaging.man_pages        the three pages: no groff warnings, every --help option
#   packaging.debs.build       packaging/build-deb.sh: the .debs, built once (fixture imufuse_debs)
#   packaging.debs.lintian     no lintian error or warning
#   packaging.debs.install     dpkg -i, checks, the installed daemon and a C client, purge (root)
#   packaging.debs.nspawn      the packages under a real systemd in a booted container
#                              (nspawn_test.sh): socket activation, READY/STATUS, sandbox, set
#                              and the admin group, reload, watchdog, crash, stop, the
#                              unconfigured standby, realtime limits, purge (root). Its
#                              bookworm tree is cached (nspawn_root.sh): ~2.5 min cold, then
#                              about a minute.
# The package build dominates: about 4 min alone on 2 cores. It runs alone
# (RUN_SERIAL) so that it does not disturb the suite's timing-sensitive tests.
set(IMUFUSE_PKG_DEBS ${CMAKE_CURRENT_BINARY_DIR}/debs)
set(_here ${CMAKE_CURRENT_SOURCE_DIR})

add_test(NAME packaging.units.verify
         COMMAND bash ${_here}/verify_units.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:imufused>)
add_test(NAME packaging.units.security
         COMMAND bash ${_here}/unit_security.sh ${PROJECT_SOURCE_DIR})
add_test(NAME packaging.config_template
         COMMAND bash ${_here}/config_template.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:imufused> $<TARGET_FILE:imufuse>)
add_test(NAME packaging.man_pages
         COMMAND bash ${_here}/man_pages.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:imufused> $<TARGET_FILE:imufuse>)
add_test(NAME packaging.debs.build
         COMMAND bash ${PROJECT_SOURCE_DIR}/packaging/build-deb.sh ${IMUFUSE_PKG_DEBS})
add_test(NAME packaging.debs.lintian
         COMMAND bash ${_here}/lintian.sh ${IMUFUSE_PKG_DEBS} ${PROJECT_SOURCE_DIR})
add_test(NAME packaging.debs.install
         COMMAND bash ${_here}/install_test.sh ${IMUFUSE_PKG_DEBS} ${PROJECT_SOURCE_DIR})
add_test(NAME packaging.debs.nspawn
         COMMAND bash ${_here}/nspawn_test.sh ${IMUFUSE_PKG_DEBS} ${PROJECT_SOURCE_DIR})

set_tests_properties(packaging.units.verify packaging.units.security packaging.config_template
                     packaging.man_pages packaging.debs.build packaging.debs.lintian packaging.debs.install
                     PROPERTIES LABELS packaging TIMEOUT 120)
set_tests_properties(packaging.debs.build PROPERTIES FIXTURES_SETUP imufuse_debs RUN_SERIAL TRUE TIMEOUT 1200)
set_tests_properties(packaging.debs.lintian PROPERTIES FIXTURES_REQUIRED imufuse_debs TIMEOUT 300)
set_tests_properties(packaging.debs.install PROPERTIES FIXTURES_REQUIRED imufuse_debs RUN_SERIAL TRUE
                     TIMEOUT 300 SKIP_RETURN_CODE 77)
# A cold run builds the tree (debootstrap, ~150 s here); the test itself takes about a
# minute, its waits bounded. 900 s bounds both on a slow mirror.
set_tests_properties(packaging.debs.nspawn PROPERTIES LABELS packaging FIXTURES_REQUIRED imufuse_debs
                     RUN_SERIAL TRUE TIMEOUT 900 SKIP_RETURN_CODE 77)

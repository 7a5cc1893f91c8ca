# Install rules and the Debian package (CPack DEB). docs/install.md describes the layout:
#   PREFIX/bin/{rigd,rigctl,rig-sim}
#   PREFIX/share/rig/{procedures,tables,examples}   found by the installed binaries from their
#                                                   own path (rig/base/install_paths.hpp)
#   /etc/rig/rigd.yaml                              the rig's configuration (a conffile)
#   /lib/systemd/system/{rigd,rig-sim}.service
#   PREFIX/share/man/man1, PREFIX/share/bash-completion/completions/rigctl, PREFIX/share/doc/rig
# `scripts/package` builds rig_<version>_<arch>.deb with it.
include(GNUInstallDirs)
# `install` and cpack install what is built (scripts/package builds the programs and the man
# pages first) instead of building every test and benchmark on the way.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY TRUE)

set(RIG_DATADIR ${CMAKE_INSTALL_DATADIR}/rig)
set(RIG_DOCDIR ${CMAKE_INSTALL_DATADIR}/doc/rig)

foreach(program IN ITEMS rigd rigctl rig-sim)
  if(TARGET ${program})
    install(TARGETS ${program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()

install(DIRECTORY ${PROJECT_SOURCE_DIR}/procedures/ DESTINATION ${RIG_DATADIR}/procedures
        FILES_MATCHING PATTERN "*.yaml")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/tables/ DESTINATION ${RIG_DATADIR}/tables
        FILES_MATCHING PATTERN "*.yaml")
install(FILES ${PROJECT_SOURCE_DIR}/config/rig-sim.yaml ${PROJECT_SOURCE_DIR}/config/sim.yaml
              ${PROJECT_SOURCE_DIR}/config/rig-lab.example.yaml
              ${PROJECT_SOURCE_DIR}/config/rig-bench.example.yaml
        DESTINATION ${RIG_DATADIR}/examples)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ins/ DESTINATION ${RIG_DATADIR}/examples/ins)
# The rig's configuration: the lab example, to be edited in place (dpkg keeps the edits).
install(FILES ${PROJECT_SOURCE_DIR}/config/rig-lab.example.yaml DESTINATION /etc/rig
        RENAME rigd.yaml)
install(FILES ${PROJECT_SOURCE_DIR}/packaging/systemd/rigd.service
              ${PROJECT_SOURCE_DIR}/packaging/systemd/rig-sim.service
        DESTINATION /lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/packaging/bash-completion/rigctl
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
file(GLOB rig_docs ${PROJECT_SOURCE_DIR}/docs/*.md)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${rig_docs} DESTINATION ${RIG_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/packaging/debian/copyright DESTINATION ${RIG_DOCDIR})

# The Debian changelog of this native package (one entry: the version and its commit).
string(TIMESTAMP rig_changelog_date "%a, %d %b %Y %H:%M:%S +0000" UTC)
set(RIG_PACKAGE_MAINTAINER "Rig lab <rig@rig-lab.org>"
    CACHE STRING "Maintainer field of the Debian package")
file(WRITE ${CMAKE_BINARY_DIR}/packaging/changelog
     "rig (${PROJECT_VERSION}) unstable; urgency=medium\n\n"
     "  * Built from ${RIG_VERSION_STRING}.\n\n"
     " -- ${RIG_PACKAGE_MAINTAINER}  ${rig_changelog_date}\n")

# Man pages from the programs' --help (help2man), compressed as Debian wants them.
find_program(RIG_HELP2MAN help2man)
find_program(RIG_GZIP gzip)
set(rig_gzipped ${CMAKE_BINARY_DIR}/packaging/changelog.gz)
if(RIG_GZIP)
  add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/packaging/changelog.gz
                     COMMAND ${RIG_GZIP} -9nkf ${CMAKE_BINARY_DIR}/packaging/changelog
                     DEPENDS ${CMAKE_BINARY_DIR}/packaging/changelog VERBATIM)
endif()
set(rig_man_rigd "the calibration rig daemon")
set(rig_man_rigctl "control and inspect the calibration rig")
set(rig_man_rig-sim "the simulated calibration rig")
# Not in the sanitizer builds: nothing installs from them, and a sanitizer report from `--help`
# would fail the build.
if(RIG_HELP2MAN AND RIG_GZIP AND NOT RIG_SANITIZE)
  foreach(program IN ITEMS rigd rigctl rig-sim)
    if(TARGET ${program})
      set(page ${CMAKE_BINARY_DIR}/man/${program}.1)
      add_custom_command(
        OUTPUT ${page}.gz
        COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/man
        COMMAND ${RIG_HELP2MAN} --no-info --no-discard-stderr --name=${rig_man_${program}}
                --version-string=${RIG_VERSION_STRING} --output=${page} $<TARGET_FILE:${program}>
        COMMAND ${RIG_GZIP} -9nf ${page}
        DEPENDS ${program} VERBATIM)
      list(APPEND rig_gzipped ${page}.gz)
      install(FILES ${page}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
    endif()
  endforeach()
else()
  message(STATUS "no man pages (help2man or gzip not found, or a sanitizer build)")
endif()
if(RIG_GZIP)
  add_custom_target(rig_packaging_files ALL DEPENDS ${rig_gzipped})
  install(FILES ${CMAKE_BINARY_DIR}/packaging/changelog.gz DESTINATION ${RIG_DOCDIR})
endif()

# ---- CPack: rig_<version>_<arch>.deb ----
execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE rig_deb_arch
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT rig_deb_arch)
  set(rig_deb_arch amd64)
endif()
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME rig)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT ${RIG_PACKAGE_MAINTAINER})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "inertial-sensor calibration rig controller")
string(CONCAT CPACK_DEBIAN_PACKAGE_DESCRIPTION
       "rigd runs a calibration rig: a rate table over Modbus, the INS over CAN\n"
       "(CANopen) and its power relay. It executes calibration procedures and\n"
       "records each run as a session. rigctl controls it; rig-sim simulates the\n"
       "whole rig for training and replay.")
set(CPACK_DEBIAN_FILE_NAME "rig_${PROJECT_VERSION}_${rig_deb_arch}.deb")
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${rig_deb_arch})
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# python3: the rigclient module in dist-packages (lintian: python-package-missing-depends-on-python).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, python3")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/packaging/debian/postinst ${PROJECT_SOURCE_DIR}/packaging/debian/prerm
    ${PROJECT_SOURCE_DIR}/packaging/debian/postrm ${PROJECT_SOURCE_DIR}/packaging/debian/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_OUTPUT_FILE_PREFIX ${CMAKE_BINARY_DIR}/package)
include(CPack)

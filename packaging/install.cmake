# Install rules and the exported CMake package `pcc_ik` (included from the
# top-level CMakeLists.txt). Layout under the prefix:
#   bin/pcc-ik, bin/pcc-ikd
#   <libdir>/libpcc_*.a, <libdir>/cmake/pcc_ik/   (targets pcc::kinematics, solver, config, lcmtypes)
#   <libdir>/pcc-ik/liblcm.so.1                  (LCM's runtime, private to pcc-ik: the binaries
#                                                 find it by a relative RPATH, consumers by pcc::lcm)
#   include/pcc/*.hpp                            (library headers and the generated LCM headers)
#   include/pcc-ik/lcm/                          (LCM's headers, for pcc::lcm)
#   share/pcc-ik/{lcmtypes,config}/, share/java/pcc_lcmtypes.jar, share/doc/pcc-ik/
#   etc/pcc-ik/pcc-ik.yaml, lib/systemd/system/pcc-ikd.service   (absolute in the .deb)
set(PCC_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/pcc_ik")
set(PCC_LCM_LIBDIR "${CMAKE_INSTALL_LIBDIR}/pcc-ik")
set(PCC_LCM_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}/pcc-ik")

# LCM from the wheel: its shared library and headers go with the package, so
# nothing installed refers to the build tree or the .venv.
get_target_property(_pcc_lcm_so lcm IMPORTED_LOCATION_RELEASE)
if(NOT _pcc_lcm_so)
  get_target_property(_pcc_lcm_so lcm IMPORTED_LOCATION)
endif()
get_target_property(_pcc_lcm_inc lcm INTERFACE_INCLUDE_DIRECTORIES)
install(FILES "${_pcc_lcm_so}" DESTINATION ${PCC_LCM_LIBDIR} RENAME liblcm.so.1)
install(DIRECTORY "${_pcc_lcm_inc}/lcm" DESTINATION ${PCC_LCM_INCLUDEDIR} FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")

file(RELATIVE_PATH _pcc_bin_to_lcm "/${CMAKE_INSTALL_BINDIR}" "/${PCC_LCM_LIBDIR}")
set_target_properties(pcc-ikd PROPERTIES INSTALL_RPATH "$ORIGIN/${_pcc_bin_to_lcm}")

set_target_properties(pcc-timer-floor PROPERTIES INSTALL_RPATH "$ORIGIN/${_pcc_bin_to_lcm}")
install(TARGETS pcc-ik pcc-ikd pcc-timer-floor RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS pcc_kinematics pcc_solver pcc_config pcc_lcmtypes EXPORT pcc_ikTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/pcc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${pcc_lcm_cpp_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pcc)
install(FILES ${PCC_LCMTYPES} DESTINATION ${CMAKE_INSTALL_DATADIR}/pcc-ik/lcmtypes)
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pcc-ik/config FILES_MATCHING PATTERN "*.yaml")
# The installed /etc/pcc-ik/pcc-ik.yaml is config/default.yaml with
# daemon.require_enable on: a daemon installed beside a real arm moves nothing
# until an operator sends ENABLE (docs/deployment.md). The bundled configs keep
# it off, so that recorded logs and existing clients work as they did.
file(READ config/default.yaml _pcc_etc_yaml)
string(REPLACE "  rate_hz: 1000\n"
       "  rate_hz: 1000\n  require_enable: true     # nothing moves until ENABLE (command_t on PCC_COMMAND)\n"
       _pcc_etc_yaml "${_pcc_etc_yaml}")
if(NOT _pcc_etc_yaml MATCHES "require_enable: true")
  message(FATAL_ERROR "packaging/install.cmake: config/default.yaml has no '  rate_hz: 1000' line to put require_enable after")
endif()
file(WRITE "${PROJECT_BINARY_DIR}/packaging/pcc-ik.yaml" "${_pcc_etc_yaml}")
install(FILES "${PROJECT_BINARY_DIR}/packaging/pcc-ik.yaml" DESTINATION ${PCC_INSTALL_SYSCONFDIR})
install(FILES README.md LICENSE CITATION.cff DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/pcc-ik)
# The docs the README links to (its links are relative: docs/...), and the man pages.
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/pcc-ik/docs FILES_MATCHING PATTERN "*.md" PATTERN "*.png"
        PATTERN "man" EXCLUDE)
install(FILES docs/man/pcc-ikd.1 docs/man/pcc-ik.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
if(TARGET pcc_lcmtypes_java)
  install_jar(pcc_lcmtypes_java DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
endif()

# The systemd unit names the installed binary and configuration, so it is
# written at install time, when the final prefix (--prefix, or /usr in the .deb) is known.
install(CODE "
  set(PCC_BINDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}\")
  set(PCC_DOCDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/doc/pcc-ik\")
  if(IS_ABSOLUTE \"${PCC_INSTALL_SYSCONFDIR}\")
    set(PCC_CONFIG_FILE \"${PCC_INSTALL_SYSCONFDIR}/pcc-ik.yaml\")
  else()
    set(PCC_CONFIG_FILE \"\${CMAKE_INSTALL_PREFIX}/${PCC_INSTALL_SYSCONFDIR}/pcc-ik.yaml\")
  endif()
  configure_file(\"${PROJECT_SOURCE_DIR}/packaging/pcc-ikd.service.in\"
                 \"${PROJECT_BINARY_DIR}/packaging/pcc-ikd.service\" @ONLY)
")
install(FILES "${PROJECT_BINARY_DIR}/packaging/pcc-ikd.service" DESTINATION ${PCC_INSTALL_UNITDIR})

install(EXPORT pcc_ikTargets NAMESPACE pcc:: DESTINATION ${PCC_CMAKE_DIR})
configure_package_config_file(packaging/pcc_ikConfig.cmake.in "${PROJECT_BINARY_DIR}/pcc_ikConfig.cmake"
                              INSTALL_DESTINATION ${PCC_CMAKE_DIR}
                              PATH_VARS PCC_LCM_LIBDIR PCC_LCM_INCLUDEDIR)
# 0.x: a minor release may change the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/pcc_ikConfigVersion.cmake" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/pcc_ikConfig.cmake" "${PROJECT_BINARY_DIR}/pcc_ikConfigVersion.cmake"
        DESTINATION ${PCC_CMAKE_DIR})

# Debian package: `cmake --preset package && cmake --build --preset package &&
# (cd build/package && cpack -G DEB)` gives pcc-ik_<version>_amd64.deb.
# The `package` preset installs to /usr with /etc/pcc-ik and /lib/systemd/system
# (absolute, hence CPACK_SET_DESTDIR).
set(CPACK_PACKAGE_NAME pcc-ik)
set(CPACK_PACKAGE_VENDOR "pcc-ik")
set(CPACK_PACKAGE_CONTACT "pcc-ik maintainers <pcc-ik@users.noreply.github.com>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION
    "pcc-ikd turns a stream of LCM target tip poses into the minimal-change segment parameters of a\nthree-segment continuum robot every tick (closed-form PCC kinematics after Li, Myszka and Murray,\nIEEE RA-L 2024). Also: the pcc-ik command-line tool (JSON lines), the C++ libraries, headers and\nCMake package, the LCM message definitions and a Java types jar for lcm-spy.")
set(CPACK_RESOURCE_FILE_LICENSE "${PROJECT_SOURCE_DIR}/LICENSE")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_SET_DESTDIR ON)
set(CPACK_GENERATOR DEB)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # pcc-ik_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "${PROJECT_HOMEPAGE_URL}")
# Run-time Depends from the binaries' libraries (dpkg-shlibdeps); the private
# liblcm.so.1 ships inside the package. The headers' dependencies are for
# building against the CMake package, so they are recommended, not required.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libeigen3-dev (>= 3.4), libyaml-cpp-dev")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "default-jre-headless")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA "${PROJECT_SOURCE_DIR}/packaging/debian/conffiles")
include(CPack)

# Debian package of the workbench and CLI: `cpack -G DEB` in the build folder.
set(CPACK_PACKAGE_NAME "hyperservo")
set(CPACK_PACKAGE_VENDOR "HyperServo")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Learning-based visual servoing workbench (HPN-NC)")
set(CPACK_PACKAGE_CONTACT "HyperServo developers")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
include(CPack)

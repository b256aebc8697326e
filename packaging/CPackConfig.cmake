# Debian package of the workbench and CLI: `cpack -G DEB` in the build folder.
install(FILES packaging/desktop/io.github.hyperservo.HyperServo.desktop
        DESTINATION ${CMAKE_INSTALL_DATADIR}/applications)
install(FILES packaging/desktop/io.github.hyperservo.HyperServo.metainfo.xml
        DESTINATION ${CMAKE_INSTALL_DATADIR}/metainfo)
install(FILES packaging/desktop/hyperservo.svg
        DESTINATION ${CMAKE_INSTALL_DATADIR}/icons/hicolor/scalable/apps)
# Debian keeps each package's licence as /usr/share/doc/PACKAGE/copyright.
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hyperservo RENAME copyright)
install(FILES CITATION.cff DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hyperservo)

set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGE_NAME "hyperservo")
set(CPACK_PACKAGE_VENDOR "HyperServo")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Learning-based visual servoing workbench (HPN-NC)")
set(CPACK_RESOURCE_FILE_LICENSE "${PROJECT_SOURCE_DIR}/LICENSE")
set(CPACK_PACKAGE_CONTACT "HyperServo developers <hyperservo@example.org>")
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_DEBIAN_PACKAGE_SECTION "science")
# dpkg-shlibdeps derives the library packages (Qt 6, LibTorch, OpenCV, Bullet...) from the binary.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# LibTorch runs ~5x slower on the reference BLAS that it would otherwise pick.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libopenblas0-openmp, qt6-qpa-plugins")
# The Qt platform plugins (xcb for a desktop, offscreen for gui --headless) are a separate package.
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
include(CPack)

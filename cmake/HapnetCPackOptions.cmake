# CPACK_PROJECT_CONFIG_FILE: read by cpack for each generator, CPACK_GENERATOR being that one.
#
# The .deb installs under CPACK_PACKAGING_INSTALL_PREFIX (/usr), but the units and the configs
# for /etc/hapnet hold absolute paths fixed when the build folder was configured
# (cmake/HapnetDeploy.cmake). A build folder configured for another prefix (the default
# /usr/local) would give a package whose units start /usr/local/bin/hapnet-master, whose configs
# land in /usr/local/etc/hapnet and name /usr/local/share/hapnet/scenarios, none of which the
# package provides. Refuse that instead of writing a broken package.
string(REGEX REPLACE "(.)/+$" "\\1" _hapnet_configured "${CPACK_HAPNET_CONFIGURED_PREFIX}")
string(REGEX REPLACE "(.)/+$" "\\1" _hapnet_packaging "${CPACK_PACKAGING_INSTALL_PREFIX}")
if(CPACK_GENERATOR STREQUAL "DEB" AND NOT _hapnet_configured STREQUAL _hapnet_packaging)
  message(FATAL_ERROR
    "hapnet: this build folder is configured with CMAKE_INSTALL_PREFIX="
    "${CPACK_HAPNET_CONFIGURED_PREFIX}, the .deb installs under "
    "${CPACK_PACKAGING_INSTALL_PREFIX}. Make the package from a build folder configured for it:\n"
    "  cmake -S <source> -B <dir> -DCMAKE_INSTALL_PREFIX=${CPACK_PACKAGING_INSTALL_PREFIX}\n"
    "  cmake --build <dir> && (cd <dir> && cpack -G DEB)")
endif()

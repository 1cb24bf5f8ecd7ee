# Deployment files whose contents depend on the install paths. They are generated at configure
# time into the build folder, with the absolute paths of GNUInstallDirs as configured
# (CMAKE_INSTALL_PREFIX); `cmake --install --prefix P` does not change them, so configure with
# the prefix the files will live under (-DCMAKE_INSTALL_PREFIX=/usr for the .deb).
#
#   ${PROJECT_BINARY_DIR}/etc/hapnet/    the per-host configs of deploy/two-host/, for
#                                        ${CMAKE_INSTALL_FULL_SYSCONFDIR}/hapnet; in the YAML,
#                                        "../scenarios/", "../config/" and "../security/"
#                                        become their installed folders under share
#   ${PROJECT_BINARY_DIR}/systemd/       the units, from deploy/systemd/*.service.in
#   ${PROJECT_BINARY_DIR}/debian/conffiles  the .deb's conffiles: the files above, under /etc
#
# Sets HAPNET_ETC_DIR (where they are installed), HAPNET_ETC_FILES, HAPNET_SYSTEMD_UNITS and
# HAPNET_DEB_CONFFILES (absolute paths of the generated files).
include_guard(GLOBAL)
include(GNUInstallDirs)

# Writes only when the text changes, so that an unchanged file keeps its time stamp.
function(hapnet_write_if_different path content)
  if(EXISTS "${path}")
    file(READ "${path}" old)
    if(old STREQUAL content)
      return()
    endif()
  endif()
  file(WRITE "${path}" "${content}")
endfunction()

set(HAPNET_ETC_DIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}/hapnet")

function(hapnet_generate_deploy_files)
  # Per-host configs. They name the Cyclone XML and the security folder relative to themselves,
  # which resolves inside ${HAPNET_ETC_DIR}; only the scenarios live elsewhere.
  set(_hapnet_two_host "${PROJECT_SOURCE_DIR}/deploy/two-host")
  set(HAPNET_ETC_FILES "")
  foreach(name master.yaml slave.yaml analyzer.yaml
               cyclonedds-master-host.xml cyclonedds-slave-host.xml cyclonedds-analyzer-host.xml)
    set(src "${_hapnet_two_host}/${name}")
    set(dst "${PROJECT_BINARY_DIR}/etc/hapnet/${name}")
    file(READ "${src}" text)
    if(name MATCHES "\\.yaml$")
      # The scenario paths, and the comments' pointers to files that stay under share.
      foreach(dir scenarios config security)
        string(REPLACE "../${dir}/" "${CMAKE_INSTALL_FULL_DATADIR}/hapnet/${dir}/" text "${text}")
      endforeach()
    endif()
    hapnet_write_if_different("${dst}" "${text}")
    set_property(DIRECTORY "${PROJECT_SOURCE_DIR}" APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${src}")
    list(APPEND HAPNET_ETC_FILES "${dst}")
  endforeach()

  # systemd units (@CMAKE_INSTALL_FULL_BINDIR@, @CMAKE_INSTALL_FULL_SYSCONFDIR@,
  # @CMAKE_INSTALL_FULL_DOCDIR@); configure_file re-runs the configure step when a template changes.
  set(HAPNET_SYSTEMD_UNITS "")
  foreach(unit hapnet-master hapnet-slave hapnet-analyzer)
    configure_file("${PROJECT_SOURCE_DIR}/deploy/systemd/${unit}.service.in"
                   "${PROJECT_BINARY_DIR}/systemd/${unit}.service" @ONLY)
    list(APPEND HAPNET_SYSTEMD_UNITS "${PROJECT_BINARY_DIR}/systemd/${unit}.service")
  endforeach()

  # dpkg conffiles: kept over upgrades when edited, asked about when both sides changed.
  set(_hapnet_conffiles "")
  foreach(file IN LISTS HAPNET_ETC_FILES)
    get_filename_component(name "${file}" NAME)
    string(APPEND _hapnet_conffiles "${HAPNET_ETC_DIR}/${name}\n")
  endforeach()
  set(HAPNET_DEB_CONFFILES "${PROJECT_BINARY_DIR}/debian/conffiles")
  hapnet_write_if_different("${HAPNET_DEB_CONFFILES}" "${_hapnet_conffiles}")

  set(HAPNET_ETC_FILES "${HAPNET_ETC_FILES}" PARENT_SCOPE)
  set(HAPNET_SYSTEMD_UNITS "${HAPNET_SYSTEMD_UNITS}" PARENT_SCOPE)
  set(HAPNET_DEB_CONFFILES "${HAPNET_DEB_CONFFILES}" PARENT_SCOPE)
endfunction()
hapnet_generate_deploy_files()

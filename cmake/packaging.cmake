# Install layout and Debian packages (CPack DEB), three components:
#   hydroctl           hydrod, hydroctl, systemd units, sysusers/tmpfiles,
#                      /etc/hydroctl/hydroctl.json (conffile), docs, man pages
#   hydroctl-firmware  the two .hex images `hydroctl flash` writes (Architecture: all)
#   hydroctl-sim       mega-sim and the firmware ELFs it runs
# scripts/package.sh builds them; docs/packaging.md describes the layout.
# Included from the top-level CMakeLists.txt after every component, so the
# targets it installs (hydrod, hydroctl, mega-sim, the firmware) are known.

set(pkg_dir ${PROJECT_SOURCE_DIR}/scripts/packaging)

# System paths are absolute only for a system install (prefix /usr, as the
# packages use); any other prefix (/usr/local, a scratch tree) keeps them
# under it, where systemd also looks (/usr/local/lib/systemd/system).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_get_variable(unit_dir systemd systemdsystemunitdir)
    pkg_get_variable(sysusers_dir systemd sysusersdir)
    pkg_get_variable(tmpfiles_dir systemd tmpfilesdir)
  endif()
  if(NOT unit_dir)
    set(unit_dir /lib/systemd/system)  # Debian 12's
  endif()
  if(NOT sysusers_dir)
    set(sysusers_dir /usr/lib/sysusers.d)
  endif()
  if(NOT tmpfiles_dir)
    set(tmpfiles_dir /usr/lib/tmpfiles.d)
  endif()
else()
  set(unit_dir ${CMAKE_INSTALL_LIBDIR}/systemd/system)
  set(sysusers_dir ${CMAKE_INSTALL_LIBDIR}/sysusers.d)
  set(tmpfiles_dir ${CMAKE_INSTALL_LIBDIR}/tmpfiles.d)
endif()
set(HYDRO_UNIT_DIR ${unit_dir} CACHE INTERNAL "where the systemd units install")
set(doc_dir ${CMAKE_INSTALL_DATADIR}/doc)
set(share_dir ${CMAKE_INSTALL_DATADIR}/hydroctl)

# ---------------------------------------------------------------- man pages
# scdoc sources in docs/man; gzip -9n (no name, no time stamp) keeps the
# package reproducible.
find_program(HYDRO_SCDOC scdoc)
find_program(HYDRO_GZIP gzip)
if(NOT HYDRO_SCDOC OR NOT HYDRO_GZIP)
  message(FATAL_ERROR "the man pages need scdoc and gzip: ./scripts/install-deps.sh")
endif()
set(man_out ${CMAKE_BINARY_DIR}/man)
set(man_pages)
function(hydro_man page section component)
  set(src ${PROJECT_SOURCE_DIR}/docs/man/${page}.${section}.scd)
  set(out ${man_out}/${page}.${section}.gz)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${man_out}
    COMMAND sh -c "'${HYDRO_SCDOC}' < '${src}' | '${HYDRO_GZIP}' -9n > '${out}'"
    DEPENDS ${src} COMMENT "man ${page}(${section})" VERBATIM)
  install(FILES ${out} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section} COMPONENT ${component})
  set(man_pages ${man_pages} ${out} PARENT_SCOPE)
endfunction()
hydro_man(hydrod 8 hydroctl)
hydro_man(hydroctl 1 hydroctl)
hydro_man(hydroctl.json 5 hydroctl)
hydro_man(mega-sim 1 sim)
add_custom_target(hydro_man ALL DEPENDS ${man_pages})

# ---------------------------------------------------------------- changelog
# Debian wants a changelog in every package's doc directory; a native
# package's is changelog.gz, generated from the project version.
# string(TIMESTAMP) honours SOURCE_DATE_EPOCH (scripts/package.sh sets it to
# the last commit's time).
string(TIMESTAMP pkg_date "%a, %d %b %Y %H:%M:%S +0000" UTC)
set(HYDRO_PACKAGE_MAINTAINER "hydroctl maintainers <maintainers@hydroctl.invalid>"
    CACHE STRING "Maintainer field of the Debian packages")
foreach(pkg hydroctl hydroctl-firmware hydroctl-sim)
  file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/packaging/${pkg}/changelog CONTENT
"${pkg} (${PROJECT_VERSION}) unstable; urgency=medium

  * Release ${PROJECT_VERSION}: see /usr/share/doc/hydroctl/README.md.

 -- ${HYDRO_PACKAGE_MAINTAINER}  ${pkg_date}
" @ONLY)
endforeach()
set(changelogs)
foreach(pkg hydroctl hydroctl-firmware hydroctl-sim)
  set(out ${CMAKE_BINARY_DIR}/packaging/${pkg}/changelog.gz)
  add_custom_command(OUTPUT ${out}
    COMMAND sh -c "'${HYDRO_GZIP}' -9n < changelog > changelog.gz"
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/packaging/${pkg}
    DEPENDS ${CMAKE_BINARY_DIR}/packaging/${pkg}/changelog VERBATIM)
  list(APPEND changelogs ${out})
endforeach()
add_custom_target(hydro_changelogs ALL DEPENDS ${changelogs})

# ---------------------------------------------------------------- hydroctl
# hydrod and hydroctl install themselves (daemon/*/CMakeLists.txt) into the
# default component, which the top level names "hydroctl".
install(FILES ${PROJECT_SOURCE_DIR}/systemd/hydrod.service ${CMAKE_BINARY_DIR}/systemd/hydrod@.service
        DESTINATION ${unit_dir} COMPONENT hydroctl)
# The optional daily backup (docs/history.md): installed, not enabled.
install(FILES ${PROJECT_SOURCE_DIR}/systemd/hydroctl-backup.service ${PROJECT_SOURCE_DIR}/systemd/hydroctl-backup.timer
        DESTINATION ${unit_dir} COMPONENT hydroctl)
# bash-completion loads it on demand by the command's name.
install(FILES ${PROJECT_SOURCE_DIR}/daemon/hydroctl/completion/hydroctl.bash
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME hydroctl
        COMPONENT hydroctl)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/hydroctl.sysusers.conf
        DESTINATION ${sysusers_dir} RENAME hydroctl.conf COMPONENT hydroctl)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/hydroctl.tmpfiles.conf
        DESTINATION ${tmpfiles_dir} RENAME hydroctl.conf COMPONENT hydroctl)
# 0640: the config can hold MQTT and Blynk secrets. The group becomes
# hydroctl in postinst (it does not exist when the package is built).
install(FILES ${PROJECT_SOURCE_DIR}/config/hydroctl.json
        DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/hydroctl
        PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ COMPONENT hydroctl)
file(GLOB hydro_docs ${PROJECT_SOURCE_DIR}/docs/*.md ${PROJECT_SOURCE_DIR}/docs/*.svg)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${hydro_docs}
              ${PROJECT_SOURCE_DIR}/firmware-bridge/PROTOCOL.md
              ${pkg_dir}/copyright ${CMAKE_BINARY_DIR}/packaging/hydroctl/changelog.gz
        DESTINATION ${doc_dir}/hydroctl COMPONENT hydroctl)
install(FILES ${pkg_dir}/lintian/hydroctl DESTINATION ${CMAKE_INSTALL_DATADIR}/lintian/overrides
        COMPONENT hydroctl)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION ${doc_dir}/hydroctl/examples
        COMPONENT hydroctl FILES_MATCHING PATTERN "*.json")

# ---------------------------------------------------------------- firmware
if(HYDRO_FIRMWARE_ELF)
  get_filename_component(fw_dir ${HYDRO_FIRMWARE_ELF} DIRECTORY)
  install(FILES ${fw_dir}/hydro-bridge.hex ${fw_dir}/hydro-bridge-low.hex
          DESTINATION ${share_dir}/firmware COMPONENT firmware)
  install(FILES ${PROJECT_SOURCE_DIR}/firmware-bridge/README.md ${pkg_dir}/copyright
                ${CMAKE_BINARY_DIR}/packaging/hydroctl-firmware/changelog.gz
          DESTINATION ${doc_dir}/hydroctl-firmware COMPONENT firmware)
endif()

# ---------------------------------------------------------------- sim
if(TARGET mega-sim AND HYDRO_FIRMWARE_ELF)
  install(TARGETS mega-sim COMPONENT sim)
  install(FILES ${HYDRO_FIRMWARE_ELF} ${HYDRO_FIRMWARE_ELF_LOW} DESTINATION ${share_dir}/sim COMPONENT sim)
  install(FILES ${pkg_dir}/lintian/hydroctl-sim DESTINATION ${CMAKE_INSTALL_DATADIR}/lintian/overrides
          COMPONENT sim)
  install(FILES ${PROJECT_SOURCE_DIR}/firmware-bridge/sim/README.md ${pkg_dir}/copyright
                ${CMAKE_BINARY_DIR}/packaging/hydroctl-sim/changelog.gz
          DESTINATION ${doc_dir}/hydroctl-sim COMPONENT sim)
endif()

# ---------------------------------------------------------------- CPack DEB
# Descriptions: CPack indents every line and turns an empty one into " .".
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME hydroctl)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT ${HYDRO_PACKAGE_MAINTAINER})
set(CPACK_PACKAGE_DIRECTORY ${CMAKE_BINARY_DIR}/dist)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION electronics)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# CPack asks dpkg for this machine's architecture; a cross build's packages
# are the target's, which the toolchain file names (cmake/toolchains/).
if(HYDRO_DEB_ARCH)
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${HYDRO_DEB_ARCH})
endif()
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_COMPRESSION_TYPE xz)
set(CPACK_COMPONENTS_ALL hydroctl)
if(HYDRO_FIRMWARE_ELF)
  list(APPEND CPACK_COMPONENTS_ALL firmware)
  if(TARGET mega-sim)
    list(APPEND CPACK_COMPONENTS_ALL sim)
  endif()
endif()

set(CPACK_DEBIAN_HYDROCTL_PACKAGE_NAME hydroctl)
# No adduser: postinst makes the user with systemd-sysusers.
set(CPACK_DEBIAN_HYDROCTL_PACKAGE_DEPENDS "systemd, init-system-helpers (>= 1.52)")
set(CPACK_DEBIAN_HYDROCTL_PACKAGE_SUGGESTS "hydroctl-firmware, hydroctl-sim, mosquitto")
set(CPACK_DEBIAN_HYDROCTL_PACKAGE_CONTROL_EXTRA
    ${pkg_dir}/hydroctl/postinst ${pkg_dir}/hydroctl/prerm ${pkg_dir}/hydroctl/postrm
    ${pkg_dir}/hydroctl/conffiles)
set(CPACK_DEBIAN_HYDROCTL_DESCRIPTION "fuzzy-logic controller for NFT hydroponic racks
hydrod keeps the pH and TDS of a nutrient reservoir in band and its volume
near the set point, with the Mamdani fuzzy controller of Agustian et al.,
through the hydro-bridge firmware on an Arduino Mega 2560 (pH Up, pH Down,
AB mix and water pumps). Per-dose and per-day caps, lockouts, an SQLite
history, MQTT with Home Assistant discovery and Blynk.

This package holds hydrod (a systemd service, user hydroctl), the hydroctl
command line, the configuration and the documentation.")

set(CPACK_DEBIAN_FIRMWARE_PACKAGE_NAME hydroctl-firmware)
set(CPACK_DEBIAN_FIRMWARE_PACKAGE_ARCHITECTURE all)
# `hydroctl flash` (package hydroctl) writes them; with avrdude alone they
# can be flashed by firmware-bridge/README.md's recipe.
set(CPACK_DEBIAN_FIRMWARE_PACKAGE_DEPENDS avrdude)
set(CPACK_DEBIAN_FIRMWARE_PACKAGE_RECOMMENDS hydroctl)
set(CPACK_DEBIAN_FIRMWARE_PACKAGE_SHLIBDEPS OFF)
set(CPACK_DEBIAN_FIRMWARE_DESCRIPTION "Arduino Mega 2560 firmware of the hydroctl controller
The hydro-bridge firmware reads the pH, TDS, temperature and level sensors
and switches the pump relays for hydrod; it times every pulse itself, caps
it, and turns every pump off when the host goes silent. Images for
active-high and active-low relay modules; `hydroctl flash` writes one with
avrdude.")

set(CPACK_DEBIAN_SIM_PACKAGE_NAME hydroctl-sim)
set(CPACK_DEBIAN_SIM_PACKAGE_SUGGESTS hydroctl)
set(CPACK_DEBIAN_SIM_DESCRIPTION "simulated Mega 2560 and reservoir for the hydroctl controller
mega-sim runs the real hydro-bridge firmware in simavr, wired to a simulated
NFT reservoir (pH, TDS and volume, calibrated on the paper's measurements),
and offers its serial port as a pseudo-terminal: hydrod runs against it as
against a rack, without hardware.")

include(CPack)

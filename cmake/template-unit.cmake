# hydrod@.service, the per-reservoir template, is made from hydrod.service so
# the hardening is written once. `hydrod --instance NAME` reads
# /etc/hydroctl/NAME.json and has its own state directory, control socket and
# MQTT device id (daemon/common/include/hydro/common/instance.hpp, whose paths
# StateDirectory= and RuntimeDirectory= must name: tests/hydroctl checks). Every replacement must
# hit (a renamed line in hydrod.service fails configure instead of silently
# shipping a template that runs the single-rack config).
function(hydro_template_unit in out)
  file(READ ${in} text)
  set(pairs
    "Description=hydroctl hydroponic controller daemon"
    "Description=hydroctl hydroponic controller daemon, reservoir %i"
    "ExecStart=/usr/sbin/hydrod --config /etc/hydroctl/hydroctl.json"
    "ExecStart=/usr/sbin/hydrod --instance %i"
    "ExecReload=/usr/bin/hydroctl --socket /run/hydroctl/hydrod.sock reload"
    "ExecReload=/usr/bin/hydroctl --instance %i reload"
    "StateDirectory=hydroctl\n"
    "StateDirectory=hydroctl/%i\n"
    "RuntimeDirectory=hydroctl\n"
    "RuntimeDirectory=hydroctl/%i\n")
  set(header "# Generated from hydrod.service (cmake/template-unit.cmake): one hydrod per\n# reservoir, `systemctl enable --now hydrod@NAME` reads /etc/hydroctl/NAME.json;\n# `hydroctl -i NAME` talks to it.\n")
  list(LENGTH pairs n)
  math(EXPR last "${n} - 1")
  foreach(i RANGE 0 ${last} 2)
    math(EXPR j "${i} + 1")
    list(GET pairs ${i} from)
    list(GET pairs ${j} to)
    string(FIND "${text}" "${from}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "hydro_template_unit: '${from}' not found in ${in}")
    endif()
    string(REPLACE "${from}" "${to}" text "${text}")
  endforeach()
  # The single-rack install comment at the top does not apply to the template.
  string(REGEX REPLACE "^(#[^\n]*\n)+" "" text "${text}")
  file(CONFIGURE OUTPUT ${out} CONTENT "${header}${text}" @ONLY)
endfunction()

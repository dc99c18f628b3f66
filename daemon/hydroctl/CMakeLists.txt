# hydroctl: the grower's command line. The commands live in hydro_cli so
# tests run them against a real socket; main.cpp only binds the process.
add_library(hydro_cli src/cli.cpp src/support.cpp src/daemon_cmd.cpp src/config_cmd.cpp src/config_check.cpp src/client.cpp src/status_cmd.cpp
                      src/fis_cmd.cpp src/fis_batch.cpp src/fis_plots.cpp src/fis_tune.cpp src/tune_fit.cpp src/tune_fis.cpp
                      src/flash_cmd.cpp src/grower_cmd.cpp src/history_cmd.cpp src/history_plot.cpp src/instance.cpp
                      src/tune_cmd.cpp src/alerts_cmd.cpp src/bottle_cmd.cpp src/backup_cmd.cpp)
add_library(hydro::cli ALIAS hydro_cli)
target_include_directories(hydro_cli PUBLIC include PRIVATE src)
# hydro::config for `config check` (the daemon's own composed parser, without
# the daemon), hydro::serial for `ports`, hydro::history_read for
# `history --db`, hydro::backup for `backup` and `restore`. tests/hydroctl/link_deps_test.sh keeps the daemon out.
# `fis tune` runs control-bench's closed loop (hydro::bench_loop: the
# Controller against the simulator's pure plant model, no simavr).
include(${PROJECT_SOURCE_DIR}/tests/bench/control-bench/loop/loop.cmake)
target_link_libraries(hydro_cli
  PUBLIC hydro::common
  PRIVATE hydro::config hydro::fis hydro::history_read hydro::backup hydro::serial hydro::bench_loop)
hydro_warnings(hydro_cli)
# `hydroctl flash` finds the images where the hydroctl-firmware package puts them.
target_compile_definitions(hydro_cli PRIVATE
  HYDRO_FIRMWARE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/hydroctl/firmware")

add_executable(hydroctl main.cpp)
target_link_libraries(hydroctl PRIVATE hydro::cli)
hydro_warnings(hydroctl)
install(TARGETS hydroctl)

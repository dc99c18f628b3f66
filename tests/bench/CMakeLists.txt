# Benchmarks (not tests: machines are noisy). Run:
#   build/<dir>/tests/bench/bench_fis
find_package(benchmark REQUIRED)
add_executable(bench_fis fis_bench.cpp)
target_link_libraries(bench_fis PRIVATE hydro::fis hydro_fis_fuzzylite_reference benchmark::benchmark)
target_compile_definitions(bench_fis PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
hydro_warnings(bench_fis)

# FLL for the fuzzylite CLI (tests/bench/batch_vs_fuzzylite.sh).
add_executable(fis-to-fll fis_to_fll.cpp)
target_link_libraries(fis-to-fll PRIVATE hydro::fis hydro::common hydro_fis_fuzzylite_reference)
hydro_warnings(fis-to-fll)

# History store: every reading, dose, cycle, alarm, fill and event in a SQLite
# file in the state directory. No Asio: the app drives flush() from its timer,
# and QueryWorker answers queries on a thread of its own.
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.9 REQUIRED)
add_library(hydro_history src/history.cpp src/config.cpp src/query.cpp
                          src/query_worker.cpp src/sqlite.cpp)
add_library(hydro::history ALIAS hydro_history)
target_include_directories(hydro_history PUBLIC include PRIVATE src)
target_link_libraries(hydro_history PUBLIC hydro::common nlohmann_json::nlohmann_json Threads::Threads
                                     PRIVATE SQLite::SQLite3)
hydro_warnings(hydro_history)

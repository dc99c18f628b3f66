# History store: every reading, dose, cycle, alarm, fill and event in a SQLite
# file in the state directory.
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.9 REQUIRED)

# The read side: the `history` query, its rows as JSON, and a read-only
# reader of a history file. Only sqlite3 and JSON, so hydroctl links it to
# read a copied database without linking the daemon.
add_library(hydro_history_read src/query.cpp src/reader.cpp src/sqlite.cpp)
add_library(hydro::history_read ALIAS hydro_history_read)
target_include_directories(hydro_history_read PUBLIC include PRIVATE src)
target_link_libraries(hydro_history_read PUBLIC hydro::common nlohmann_json::nlohmann_json
                                          PRIVATE SQLite::SQLite3)
hydro_warnings(hydro_history_read)

# The writer, and the daemon's workers. No Asio: the app drives flush() from
# its timer; Writer writes and QueryWorker answers queries, each on a thread
# of its own, and hand results back through a callback the app posts.
add_library(hydro_history src/history.cpp src/query_worker.cpp src/retention.cpp
                          src/retention_worker.cpp src/writer.cpp)
add_library(hydro::history ALIAS hydro_history)
target_include_directories(hydro_history PUBLIC include PRIVATE src)
target_link_libraries(hydro_history PUBLIC hydro::history_read hydro::common hydro::config
                                           nlohmann_json::nlohmann_json Threads::Threads
                                     PRIVATE SQLite::SQLite3)
hydro_warnings(hydro_history)

# The backup archive (docs/history.md, "Backup and restore"): hydrod writes
# it, hydroctl verifies and restores it, so it is in neither's library.
# OpenSSL's libcrypto for SHA-256: hydrod links it already (Paho, curl).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
add_library(hydro_backup src/backup.cpp)
add_library(hydro::backup ALIAS hydro_backup)
target_include_directories(hydro_backup PUBLIC include PRIVATE src)
target_link_libraries(hydro_backup PUBLIC hydro::common
                                   PRIVATE hydro::history_read nlohmann_json::nlohmann_json SQLite::SQLite3
                                           OpenSSL::Crypto)
hydro_warnings(hydro_backup)

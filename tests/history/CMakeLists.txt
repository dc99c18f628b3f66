find_package(SQLite3 REQUIRED)
add_executable(test_history history_test.cpp paging_test.cpp query_test.cpp reader_test.cpp
                            retention_test.cpp writer_test.cpp)
target_link_libraries(test_history PRIVATE hydro::history SQLite::SQLite3 GTest::gtest_main)
hydro_warnings(test_history)
# A child process opens the database, or a worker thread runs on it
# (cmake/needs-threads.cmake: skipped under qemu-user).
hydro_discover_tests(test_history NEEDS_THREADS
  HistoryTest.CrashMidDoseIsRecoveredAsInterrupted HistoryTest.ReadOnlyDatabaseGivesAClearError
  QueryWorker.AnswersOnItsOwnThreadWhileTheWriterGoesOn QueryWorker.RunsNicerThanTheLoopThatCreatedIt
  QueryWorker.AnUnreadableDatabaseIsAnErrorNotACrash
  RetentionWorker.TheDaemonsConnectionWritesWhileARunThinsABigDatabase
  RetentionWorker.BatchSizeDoesNotChangeWhatIsKept RetentionWorker.StopsBetweenBatchesWhenDestroyed
  Writer.IdsHandedOutAreTheOnesTheRowsGetAndCarryOnAfterARestart
  Writer.AnExternalWriteLockDelaysTheWritesButNeverTheCaller
  Writer.ADoseThatCannotBeRecordedIsReportedWithTheReason
  Writer.AFailedWriteIsReportedAndTheNextOnesGoOn Writer.DestroyingItWritesEverythingQueued)

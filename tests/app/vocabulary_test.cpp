// Words that cross a seam between components that do not link each other
// are checked here, where both are linked.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <unistd.h>

#include "hydro/core/controller.hpp"
#include "hydro/history/history.hpp"

namespace hydro::app {
namespace {

TEST(Vocabulary, HistoryStoresEveryFillOutcomeOfTheCore) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hydro-vocab-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  {
    history::History h(history::HistoryConfig{}, dir.string());
    using core::FillOutcome;
    for (FillOutcome o : {FillOutcome::target_reached, FillOutcome::timeout, FillOutcome::no_rise,
                          FillOutcome::hourly_limit, FillOutcome::capacity, FillOutcome::stopped}) {
      const auto id = h.fill_started(1'000, 12.0, "test");
      EXPECT_NO_THROW(h.fill_finished(id, 2'000, 20.0, core::to_string(o))) << core::to_string(o);
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace hydro::app

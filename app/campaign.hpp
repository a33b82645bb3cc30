#pragma once
#include <string>

namespace agglo {
// `agglo campaign CAMPAIGN.toml`: packs each (shape, seed) once, runs the cases as child
// `agglo run` processes, several at once, skips those already completed, writes campaign.csv.
// Returns the exit code (non-zero when a case failed).
int run_campaign(const std::string& campaign_path, const std::string& self_exe);
}  // namespace agglo

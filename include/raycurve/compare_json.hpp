// A comparison (compare.hpp) as JSON: what `raycurve compare --json` prints. Every row, memory reading,
// study row, thesis cell and cost of the comparison with its verdicts, and `worse` as worse() says.
#pragma once

#include <nlohmann/json.hpp>

#include "raycurve/compare.hpp"

namespace raycurve {

nlohmann::json to_json(const Comparison& c);

}  // namespace raycurve

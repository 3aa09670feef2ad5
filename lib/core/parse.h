#pragma once
// Number lists on the command line ("x,y,z", "x1,y1,x2,y2,...") — one parser for every flag,
// each caller keeping its own error message (and so its own `error: ... (--flag)` text).
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace retex {

// One number: the whole of `item` (blanks around it allowed) in std::strtod's syntax. Non-finite
// spellings ("inf", "nan") parse; callers that need finite values check std::isfinite.
std::optional<double> parseNumber(std::string_view item);

// Comma-separated numbers (parseNumber each). Empty text: no numbers. An empty or bad item
// ("1,,2", "1,2,", "1,x"): nullopt, with the offending item in *bad when given.
std::optional<std::vector<double>> parseNumberList(std::string_view text, std::string* bad = nullptr);

}  // namespace retex

// placeholder: slface landmarks / eval-landmarks (filled in by its owner)
#include <iostream>
#include "args.hpp"
namespace slface::cli {
int cmd_landmarks(const std::vector<std::string>&) { std::cerr << "slface landmarks: not built yet\n"; return 1; }
int cmd_eval_landmarks(const std::vector<std::string>&) { std::cerr << "slface eval-landmarks: not built yet\n"; return 1; }
}

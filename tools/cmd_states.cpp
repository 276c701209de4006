// placeholder: slface train-states / eval-states
#include <iostream>
#include "args.hpp"
namespace slface::cli {
int cmd_train_states(const std::vector<std::string>&) { std::cerr << "slface train-states: not built yet\n"; return 1; }
int cmd_eval_states(const std::vector<std::string>&) { std::cerr << "slface eval-states: not built yet\n"; return 1; }
}

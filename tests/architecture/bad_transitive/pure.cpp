// A pure-looking source whose knotstream header includes spdlog: the architecture check must
// follow the include and reject it (see CMakeLists.txt).
#include "knotstream/leaky/logging.hpp"

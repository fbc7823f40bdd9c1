// A deliberately impure header: the architecture check must reject it (see CMakeLists.txt).
#pragma once
#include <spdlog/spdlog.h>

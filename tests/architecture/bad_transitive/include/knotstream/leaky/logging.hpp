// A deliberately impure knotstream header, reached only through pure.cpp's include.
#pragma once
#include <spdlog/spdlog.h>

# A project outside the knotstream tree that uses the installed package, as another team would.
cmake_minimum_required(VERSION 3.25)
project(knotstream_consumer LANGUAGES CXX)
find_package(knotstream 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE knotstream::client knotstream::protocol knotstream::core)

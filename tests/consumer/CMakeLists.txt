# A project outside the knotstream tree that uses the installed package, as another team would.
cmake_minimum_required(VERSION 3.25)
project(knotstream_consumer LANGUAGES CXX)
find_package(knotstream 0.1 REQUIRED)
add_executable(consumer main.cpp)
# Marker positions of a recording file or a live session: the client and the sample decoder.
target_link_libraries(consumer PRIVATE knotstream::client knotstream::session)

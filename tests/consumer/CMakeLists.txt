# A program outside raycurve built against an installed raycurve: find_package(raycurve) and its two
# targets, as a user's project would (scripts/consumer.sh builds it; CI runs that).
cmake_minimum_required(VERSION 3.25)
project(raycurve_consumer LANGUAGES CXX)
find_package(raycurve 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE raycurve::core raycurve::sim)

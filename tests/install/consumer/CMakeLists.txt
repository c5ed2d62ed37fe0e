# A project that uses an installed Kestrel as any other would: find_package and the exported
# targets, nothing else (tests/install/consumer_test.cmake builds and runs it).
cmake_minimum_required(VERSION 3.25)
project(KestrelConsumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Kestrel 0.1 REQUIRED)
add_executable(care_gain main.cpp)
# Kestrel::weights brings Kestrel::lti and Kestrel::solvers (and their dependencies) with it.
target_link_libraries(care_gain PRIVATE Kestrel::weights)

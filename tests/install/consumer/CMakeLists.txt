# A user's project: links the installed library through its CMake package.
cmake_minimum_required(VERSION 3.20)
project(qmcgi_consumer LANGUAGES C)
find_package(qmcgi 0.1 REQUIRED CONFIG)
add_executable(minimal ${QMC_EXAMPLE})
target_link_libraries(minimal PRIVATE qmcgi::qmcgi)

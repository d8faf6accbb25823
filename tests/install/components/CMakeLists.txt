# find_package(qmcgi) with the components the test asks for
# (QMC_COMPONENTS), for tests/install/check_partial_install.sh.
cmake_minimum_required(VERSION 3.20)
project(qmcgi_components C)
find_package(qmcgi REQUIRED COMPONENTS ${QMC_COMPONENTS})
message(STATUS "qmcgi modules: ${qmcgi_MODULES}")

# rigclient, the Python client of rigd's API (python/rigclient), installed as a Debian Python
# module: a package build (or `cmake --install build --component python`) puts it into
# <prefix>/lib/python3/dist-packages, where Debian's /usr/bin/python3 finds it.
set(RIG_PYTHON_INSTALL_DIR "lib/python3/dist-packages"
    CACHE STRING "Where rigclient is installed, relative to the install prefix")
install(DIRECTORY rigclient
        DESTINATION ${RIG_PYTHON_INSTALL_DIR}
        COMPONENT python
        FILES_MATCHING
        PATTERN "*.py"
        PATTERN "py.typed"
        PATTERN "__pycache__" EXCLUDE)

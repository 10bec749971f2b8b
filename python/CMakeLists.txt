# rcnav._rcnav, the engine for numpy users (pybind11 from Debian), and the rcnav package beside it
# in the build tree: PYTHONPATH=<build>/python makes `import rcnav` the package of this build
# (docs/python.md; python/setup.py builds and installs the same for pip).
set(PYBIND11_FINDPYTHON ON)
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)  # Debian's Python, the one with numpy (the first on PATH may not be)
endif()
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "pybind11 not found: the Python package is not built (scripts/setup.sh installs pybind11-dev)")
  return()
endif()

pybind11_add_module(_rcnav src/module.cc)
target_link_libraries(_rcnav PRIVATE rcnav::server rcnav::engine)
set(RCNAV_PY_DIR ${CMAKE_BINARY_DIR}/python/rcnav)
set_target_properties(_rcnav PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${RCNAV_PY_DIR})
# the package's Python files beside the module (copied again when one changes)
file(GLOB RCNAV_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rcnav/*.py ${CMAKE_CURRENT_SOURCE_DIR}/rcnav/*.pyi
     ${CMAKE_CURRENT_SOURCE_DIR}/rcnav/py.typed)
foreach(f ${RCNAV_PY_SOURCES})
  get_filename_component(n ${f} NAME)
  configure_file(${f} ${RCNAV_PY_DIR}/${n} COPYONLY)
endforeach()
set(RCNAV_PYTHON_DIR ${CMAKE_BINARY_DIR}/python PARENT_SCOPE)
set(RCNAV_PYTHON_EXE ${Python_EXECUTABLE} PARENT_SCOPE)

# `format` rewrites every C++ file of the source folders in place with clang-format (.clang-format at the root);
# `format-check` changes nothing and fails, listing the files, when one differs. Both exist only
# when clang-format is found (Debian's clang-format 14: `apt-get install clang-format`).
find_program(RCNAV_CLANG_FORMAT NAMES clang-format clang-format-14 DOC "clang-format for the format target")
if(RCNAV_CLANG_FORMAT)
  file(GLOB_RECURSE _rcnav_format_files CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/engine/*.cc ${PROJECT_SOURCE_DIR}/engine/*.h
       ${PROJECT_SOURCE_DIR}/simulator/*.cc ${PROJECT_SOURCE_DIR}/simulator/*.h
       ${PROJECT_SOURCE_DIR}/experiments/*.cc ${PROJECT_SOURCE_DIR}/experiments/*.h
       ${PROJECT_SOURCE_DIR}/server/*.cc ${PROJECT_SOURCE_DIR}/server/*.h
       ${PROJECT_SOURCE_DIR}/tests/*.cc ${PROJECT_SOURCE_DIR}/tests/*.h
       ${PROJECT_SOURCE_DIR}/bench/*.cc ${PROJECT_SOURCE_DIR}/bench/*.h)
  add_custom_target(format COMMAND ${RCNAV_CLANG_FORMAT} -i --style=file ${_rcnav_format_files}
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} COMMENT "clang-format -i (every C++ source)" VERBATIM)
  add_custom_target(format-check COMMAND ${RCNAV_CLANG_FORMAT} --dry-run --Werror --style=file ${_rcnav_format_files}
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} COMMENT "clang-format --dry-run (every C++ source)" VERBATIM)
endif()

# Writes OUT from IN (app/version.hpp.in) with the project version and the commit the build is
# made from: `git describe --always --dirty --tags` of the source tree SRC, or "unknown" when SRC
# is not the top of a git checkout or git is missing (GIT, may be empty). Run at configure time
# and at every build (target vifault_version); configure_file rewrites OUT only when its text
# changes, so nothing recompiles unless the commit did.
set(VIFAULT_COMMIT unknown)
if(GIT)
  # --no-optional-locks: never take the index lock of the checkout (a build may run beside a
  # commit in the same tree).
  execute_process(COMMAND ${GIT} --no-optional-locks -C ${SRC} rev-parse --show-toplevel
                  RESULT_VARIABLE _rc OUTPUT_VARIABLE _top ERROR_QUIET
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(_rc EQUAL 0 AND _top)
    file(REAL_PATH "${_top}" _top)
    file(REAL_PATH "${SRC}" _src)
  endif()
  if(_rc EQUAL 0 AND _top STREQUAL _src)
    execute_process(COMMAND ${GIT} --no-optional-locks -C ${SRC} describe --always --dirty --tags
                    RESULT_VARIABLE _rc OUTPUT_VARIABLE _describe ERROR_QUIET
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(_rc EQUAL 0 AND _describe)
      set(VIFAULT_COMMIT "${_describe}")
    endif()
  endif()
endif()
configure_file(${IN} ${OUT} @ONLY)

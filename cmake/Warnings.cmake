# Strict warnings for our own targets only (third-party headers are SYSTEM).
function(hydro_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
    -Wnull-dereference -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
  if(HYDRO_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# Strict warnings for our own targets only (third-party headers are SYSTEM).
# No -Wnull-dereference: GCC 12 reports it inside Boost 1.74 Asio's inlined
# scheduler even though Asio is a system header.
function(hydro_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
    -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
  if(HYDRO_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

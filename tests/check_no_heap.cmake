# Fails if a static library references heap functions: core must not allocate.
#   cmake -DNM=<nm> -DLIBRARY=<lib.a> -P check_no_heap.cmake
execute_process(COMMAND ${NM} --undefined-only --format=posix ${LIBRARY}
                OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} failed on ${LIBRARY}")
endif()
string(REPLACE "\n" ";" lines "${symbols}")
set(bad "")
foreach(line IN LISTS lines)
  string(REGEX MATCH "^[^ ]+" sym "${line}")
  # malloc family, operator new/new[] (_Znw*, _Zna*), operator delete/delete[] (_Zdl*, _Zda*).
  if(sym MATCHES "^(malloc|calloc|realloc|free|aligned_alloc|posix_memalign|memalign|valloc|_Znw.*|_Zna.*|_Zdl.*|_Zda.*|__cxa_allocate_exception|__cxa_throw)$")
    list(APPEND bad "${sym}")
  endif()
endforeach()
list(REMOVE_DUPLICATES bad)
if(bad)
  message(FATAL_ERROR "${LIBRARY} references heap or exception functions: ${bad}")
endif()
list(LENGTH lines n)
message(STATUS "${LIBRARY}: ${n} undefined symbols, none of them heap functions")

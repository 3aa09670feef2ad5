include_guard(GLOBAL)
# Project-wide warning flags, applied per target (never to dependencies).
function(retex_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(RETEX_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

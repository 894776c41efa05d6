# herdlab_warnings: the warnings of herdlab's own targets (not of its dependencies), included
# by the top level and by simcore/ when it is configured alone. HERDLAB_WERROR (on in CI,
# .ci/run) makes them errors.
if(NOT TARGET herdlab_warnings)
  option(HERDLAB_WERROR "Treat warnings in herdlab's own code as errors" OFF)
  add_library(herdlab_warnings INTERFACE)
  target_compile_options(herdlab_warnings INTERFACE -Wall -Wextra -Wshadow -Wconversion)
  if(HERDLAB_WERROR)
    target_compile_options(herdlab_warnings INTERFACE -Werror)
  endif()
endif()

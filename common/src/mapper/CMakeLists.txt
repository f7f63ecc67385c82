semmap_add_library(mapper
  SOURCES mapper.cpp
  DEPS semmap::forest semmap::map)

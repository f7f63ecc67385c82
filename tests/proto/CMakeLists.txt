# The wire conversions (proto/convert/), one file per topic; no network.
if(TARGET semmap_proto_convert)
  semmap_add_test(proto_convert_test
    SOURCES frames_test.cpp labellings_test.cpp maps_test.cpp queries_test.cpp status_test.cpp
    DEPS semmap::proto_convert)
endif()

russ_add_test(reward SOURCES dense_reward_test.cpp protocol_test.cpp catalog_test.cpp hostile_response_test.cpp LIBS russ_reward)

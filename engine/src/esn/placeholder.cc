// build placeholder until the first engine unit lands (removed then)

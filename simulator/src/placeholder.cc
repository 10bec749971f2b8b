// build placeholder until the first simulator unit lands (removed then)

// build placeholder: delete once this component has a real source file

<?xml version="1.0"?>
<!-- A comparison is the real 1.0 or 0.0 and true/false the integers 1 and 0: they take a real,
     join text as std::to_string writes them, and a Switch compares them as numbers. -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="b := 1 &lt; 2; b = 2.5; c := 3 &gt; 2; c += 0.5; msg := 'ok=' .. (3 &gt; 2); v := true; s := 'v' .. v"/>
      <Switch2 variable="{v}" case_1="true" case_2="1">
        <Script code="took := 'true'"/>
        <Script code="took := 'one'"/>
        <Script code="took := 'default'"/>
      </Switch2>
    </Sequence>
  </BehaviorTree>
</root>

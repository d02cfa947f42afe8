<?xml version="1.0"?>
<!-- A subtree's <TreeNodesModel> defaults fill the ports a call leaves out, as Groot2 writes
     them: `speed` is read; `unused` is declared with a default the tree never reads. -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <SubTree ID="Fly" out="{first}"/>
      <SubTree ID="Fly" speed="5" out="{second}"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Fly">
    <Script code="out := 'v' .. speed"/>
  </BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="Fly">
      <input_port name="speed" default="2"/>
      <input_port name="unused" default="1"/>
      <output_port name="out"/>
    </SubTree>
  </TreeNodesModel>
</root>

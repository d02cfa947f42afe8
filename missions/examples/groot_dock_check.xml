<?xml version="1.0" encoding="UTF-8"?>
<!-- Built-in nodes only, as Groot2 saves a tree (BT.CPP 4): a docking check retried three times
     in a subtree with _autoremap, pre/post conditions (_skipIf, _onSuccess) and scripts;
     `icedock tick missions/examples/groot_dock_check.xml` reports "docked after 2 attempts". -->
<root BTCPP_format="4"
      main_tree_to_execute="DockCheck">
  <BehaviorTree ID="DockCheck">
    <Sequence>
      <Script code="battery := 0.8; attempts := 0; docked := false"/>
      <RetryUntilSuccessful num_attempts="3">
        <SubTree ID="Attempt"
                 _autoremap="true"/>
      </RetryUntilSuccessful>
      <Script code="report := 'docked after ' .. attempts .. ' attempts'"
              _skipIf="!docked"/>
    </Sequence>
  </BehaviorTree>

  <BehaviorTree ID="Attempt">
    <Sequence>
      <Script code="attempts += 1; battery -= 0.1"/>
      <Sleep msec="200"
             _skipIf="attempts == 1"/>
      <ScriptCondition code="battery &lt; 0.65"
                       _onSuccess="docked = true"/>
    </Sequence>
  </BehaviorTree>

  <!-- Description of Node Models (used by Groot) -->
  <TreeNodesModel>
    <SubTree ID="Attempt"
             editable="true"/>
  </TreeNodesModel>

</root>

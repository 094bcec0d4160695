<robot name="onshape">
  <link name="hip_part">
    <visual>
      <origin xyz="8.9189949305283120799e-18 0.27092900067691999544 -0.021999999999999995254" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///hip_part.stl" />
      </geometry>
      <material name="hip_part_material">
        <color rgba="0.76862745098039220171 0.88627450980392152857 0.95294117647058818044 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="8.9189949305283120799e-18 0.27092900067691999544 -0.021999999999999995254" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///hip_part.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="2.0425389630288760601e-17 -5.5511151231257827021e-17 -0.013541487382732182373" rpy="0 0 0" />
      <mass value="43.978349764609049544" />
      <inertia ixx="4.6258306252989944696" ixy="3.0409806295409462086e-16" ixz="0" iyy="1.3050696127197511931" iyz="0" izz="5.9197242798244626982" />
    </inertial>
  </link>
  <link name="hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="hip_frame" type="fixed">
    <origin xyz="2.4027501270446963816e-19 -0.22000000000000002887 0.0024999999999999996184" rpy="0 -0 0" />
    <parent link="hip_part" />
    <child link="hip" />
    <axis xyz="0 0 0" />
  </joint>
  <link name="motor_part">
    <visual>
      <origin xyz="5.5511151231257827021e-17 -0.087999999999999967137 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
      <material name="actuator_material">
        <color rgba="1 0 0 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="5.5511151231257827021e-17 -0.087999999999999967137 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
      <material name="motor_part_material">
        <color rgba="0.61568627450980395466 0.81176470588235294379 0.92941176470588238168 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.9271666106817245563e-17 -0.017875862058824534828 -0.18771294080586725661" rpy="0 0 0" />
      <mass value="1.9686111325898227875" />
      <inertia ixx="0.038264330306084837208" ixy="9.8243428473424756588e-19" ixz="-3.3361726516500853527e-18" iyy="0.037336736935094913536" iyz="0.0031218634824534494815" izz="0.0015134483226646423207" />
    </inertial>
  </link>
  <link name="axis_1">
    <visual>
      <origin xyz="0 0 0.49499999999999999556" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
      <material name="axis_1_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0.49499999999999999556" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218755426e-19 -1.0103336092965668551e-18 -0.049500000000000099476" rpy="0 0 0" />
      <mass value="0.084674561394042349716" />
      <inertia ixx="7.4921110353466270214e-05" ixy="0" ixz="0" iyy="7.4921110353466270214e-05" iyz="0" izz="1.1526324669764020852e-05" />
    </inertial>
  </link>
  <link name="closedloop1_A">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop1_A_frame" type="fixed">
    <origin xyz="0 0 -0.09900000000000008793" rpy="0 -0 0" />
    <parent link="axis_1" />
    <child link="closedloop1_A" />
    <axis xyz="0 0 0" />
  </joint>
  <joint name="motor_4" type="prismatic">
    <origin xyz="0 0 -0.48779999999999995586" rpy="0 -0 0" />
    <parent link="motor_part" />
    <child link="axis_1" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
    <joint_properties friction="0.0" />
  </joint>
  <link name="motor_part_2">
    <visual>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
      <material name="motor_part_material">
        <color rgba="0.61568627450980395466 0.81176470588235294379 0.92941176470588238168 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
    </collision>
    <visual>
      <origin xyz="-1.3877787807814456755e-17 -0.08800000000000007816 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
      <material name="actuator_material">
        <color rgba="1 0 0 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="-1.3877787807814456755e-17 -0.08800000000000007816 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="-4.6049761876997009531e-18 -0.017875862058824572992 -0.18771294080586725661" rpy="0 0 0" />
      <mass value="1.9686111325898227875" />
      <inertia ixx="0.038264330306084837208" ixy="-2.4550009275949174121e-19" ixz="8.3367478941690658038e-19" iyy="0.037336736935094913536" iyz="0.0031218634824534559867" izz="0.0015134483226646464407" />
    </inertial>
  </link>
  <link name="axis_1_2">
    <visual>
      <origin xyz="0 0 0.49499999999999999556" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
      <material name="axis_1_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0.49499999999999999556" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218755426e-19 -1.0103336092965668551e-18 -0.049500000000000099476" rpy="0 0 0" />
      <mass value="0.084674561394042349716" />
      <inertia ixx="7.4921110353466270214e-05" ixy="0" ixz="0" iyy="7.4921110353466270214e-05" iyz="0" izz="1.1526324669764020852e-05" />
    </inertial>
  </link>
  <link name="closedloop2_A">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop2_A_frame" type="fixed">
    <origin xyz="0 0 -0.09900000000000008793" rpy="0 -0 0" />
    <parent link="axis_1_2" />
    <child link="closedloop2_A" />
    <axis xyz="0 0 0" />
  </joint>
  <joint name="motor_1" type="prismatic">
    <origin xyz="0 0 -0.48779999999999995586" rpy="0 -0 0" />
    <parent link="motor_part_2" />
    <child link="axis_1_2" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
    <joint_properties friction="0.0" />
  </joint>
  <link name="motor_part_3">
    <visual>
      <origin xyz="1.3877787807814456755e-17 -0.08800000000000007816 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
      <material name="actuator_material">
        <color rgba="1 0 0 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="1.3877787807814456755e-17 -0.08800000000000007816 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
      <material name="motor_part_material">
        <color rgba="0.61568627450980395466 0.81176470588235294379 0.92941176470588238168 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="4.9456807301070791942e-18 -0.017875862058824572992 -0.18771294080586725661" rpy="0 0 0" />
      <mass value="1.9686111325898227875" />
      <inertia ixx="0.038264330306084837208" ixy="2.4567365823800514681e-19" ixz="-8.3426418700989023138e-19" iyy="0.037336736935094913536" iyz="0.0031218634824534559867" izz="0.0015134483226646464407" />
    </inertial>
  </link>
  <link name="axis_1_3">
    <visual>
      <origin xyz="0 0 0.49499999999999999556" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
      <material name="axis_1_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0.49499999999999999556" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218755426e-19 -1.0103336092965668551e-18 -0.049500000000000099476" rpy="0 0 0" />
      <mass value="0.084674561394042349716" />
      <inertia ixx="7.4921110353466270214e-05" ixy="0" ixz="0" iyy="7.4921110353466270214e-05" iyz="0" izz="1.1526324669764020852e-05" />
    </inertial>
  </link>
  <link name="closedloop3_A">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop3_A_frame" type="fixed">
    <origin xyz="0 0 -0.09900000000000008793" rpy="0 -0 0" />
    <parent link="axis_1_3" />
    <child link="closedloop3_A" />
    <axis xyz="0 0 0" />
  </joint>
  <joint name="motor_2" type="prismatic">
    <origin xyz="0 0 -0.48779999999999995586" rpy="0 -0 0" />
    <parent link="motor_part_3" />
    <child link="axis_1_3" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
    <joint_properties friction="0.0" />
  </joint>
  <link name="motor_part_4">
    <visual>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
      <material name="motor_part_material">
        <color rgba="0.61568627450980395466 0.81176470588235294379 0.92941176470588238168 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.087999999999999967137 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
      <material name="actuator_material">
        <color rgba="1 0 0 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 -0.087999999999999967137 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7035227120368885576e-19 -0.017875862058824534828 -0.18771294080586725661" rpy="0 0 0" />
      <mass value="1.9686111325898227875" />
      <inertia ixx="0.038264330306084837208" ixy="8.6782739256691254621e-23" ixz="-2.9469879649178820854e-22" iyy="0.037336736935094913536" iyz="0.0031218634824534494815" izz="0.0015134483226646423207" />
    </inertial>
  </link>
  <link name="axis_2">
    <visual>
      <origin xyz="0 0 0.59400100000000011224" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
      <material name="axis_2_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0.59400100000000011224" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218745797e-19 -1.0103336092965670477e-18 -0.049499500000000029587" rpy="0 0 0" />
      <mass value="0.084673706095442294317" />
      <inertia ixx="7.4918956465479033123e-05" ixy="0" ixz="0" iyy="7.4918956465479033123e-05" iyz="0" izz="1.1526208242242088692e-05" />
    </inertial>
  </link>
  <link name="closedloop4_A">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop4_A_frame" type="fixed">
    <origin xyz="0 0 -0.098998999999999948152" rpy="0 -0 0" />
    <parent link="axis_2" />
    <child link="closedloop4_A" />
    <axis xyz="0 0 0" />
  </joint>
  <joint name="motor_3" type="prismatic">
    <origin xyz="0 0 -0.49860000000000009868" rpy="0 -0 0" />
    <parent link="motor_part_4" />
    <child link="axis_2" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
    <joint_properties friction="0.0" />
  </joint>
  <link name="motor_part_5">
    <visual>
      <origin xyz="0 -0.088000000000000022649 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
      <material name="actuator_material">
        <color rgba="1 0 0 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 -0.088000000000000022649 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
      <material name="motor_part_material">
        <color rgba="0.61568627450980395466 0.81176470588235294379 0.92941176470588238168 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7035227120368885576e-19 -0.017875862058824552175 -0.18771294080586725661" rpy="0 0 0" />
      <mass value="1.9686111325898227875" />
      <inertia ixx="0.038264330306084837208" ixy="8.678273925669137217e-23" ixz="-2.9469879649178820854e-22" iyy="0.037336736935094913536" iyz="0.0031218634824534525173" izz="0.0015134483226646438386" />
    </inertial>
  </link>
  <link name="axis_2_2">
    <visual>
      <origin xyz="0 0 0.59400100000000011224" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
      <material name="axis_2_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0.59400100000000011224" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218745797e-19 -1.0103336092965670477e-18 -0.049499500000000029587" rpy="0 0 0" />
      <mass value="0.084673706095442294317" />
      <inertia ixx="7.4918956465479033123e-05" ixy="0" ixz="0" iyy="7.4918956465479033123e-05" iyz="0" izz="1.1526208242242088692e-05" />
    </inertial>
  </link>
  <link name="closedloop5_A">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop5_A_frame" type="fixed">
    <origin xyz="0 0 -0.098998999999999948152" rpy="0 -0 0" />
    <parent link="axis_2_2" />
    <child link="closedloop5_A" />
    <axis xyz="0 0 0" />
  </joint>
  <joint name="motor_5" type="prismatic">
    <origin xyz="0 0 -0.49860000000000009868" rpy="0 -0 0" />
    <parent link="motor_part_5" />
    <child link="axis_2_2" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
    <joint_properties friction="0.0" />
  </joint>
  <link name="motor_part_6">
    <visual>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
      <material name="motor_part_material">
        <color rgba="0.61568627450980395466 0.81176470588235294379 0.92941176470588238168 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///motor_part.stl" />
      </geometry>
    </collision>
    <visual>
      <origin xyz="2.7755575615628913511e-17 -0.088000000000000022649 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
      <material name="actuator_material">
        <color rgba="1 0 0 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="2.7755575615628913511e-17 -0.088000000000000022649 -0.19800000000000000933" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///actuator.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="9.7210091890104684975e-18 -0.017875862058824552175 -0.18771294080586725661" rpy="0 0 0" />
      <mass value="1.9686111325898227875" />
      <inertia ixx="0.038264330306084837208" ixy="4.9126053373675284453e-19" ixz="-1.668233675223288541e-18" iyy="0.037336736935094913536" iyz="0.0031218634824534525173" izz="0.0015134483226646438386" />
    </inertial>
  </link>
  <link name="part_4">
    <visual>
      <origin xyz="0 0 -0.6930000000000000604" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///part_4.stl" />
      </geometry>
      <material name="part_4_material">
        <color rgba="0.2313725490196078538 0.38039215686274507888 0.7058823529411765163 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.6930000000000000604" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///part_4.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218745797e-19 1.0103336092965664699e-18 -0.09899999999999996303" rpy="0 0 0" />
      <mass value="0.16934912278808464392" />
      <inertia ixx="0.00056478990881843695905" ixy="0" ixz="0" iyy="0.00056478990881843695905" iyz="0" izz="2.3052649339528024763e-05" />
    </inertial>
  </link>
  <link name="foot_part">
    <visual>
      <origin xyz="0 -0.10478907385791688678 -0.027499999999999968914" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///foot_part.stl" />
      </geometry>
      <material name="foot_part_material">
        <color rgba="0.61568627450980395466 0.81176470588235294379 0.92941176470588238168 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 -0.10478907385791688678 -0.027499999999999968914" rpy="0 -0 0" />
      <geometry>
        <mesh filename="package:///foot_part.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="-0.01271497996931902387 -0.10480129214087557932 -0.05086823454162686664" rpy="0 0 0" />
      <mass value="1.2962021735874540429" />
      <inertia ixx="0.0095471082597448717749" ixy="2.0137177783308284061e-07" ixz="-6.8096389546425139302e-05" iyy="0.010888231984973387526" iyz="3.8751235959397517197e-07" izz="0.020084784381139409587" />
    </inertial>
  </link>
  <link name="foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="foot_frame" type="fixed">
    <origin xyz="-0.01474114045414495755 -0.10478907385791688678 -0.058000000000000051514" rpy="0 -0 0" />
    <parent link="foot_part" />
    <child link="foot" />
    <axis xyz="0 0 0" />
  </joint>
  <link name="axis_1_4">
    <visual>
      <origin xyz="0 5.5511151231257827021e-17 0.49500000000000005107" rpy="-3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
      <material name="axis_1_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 5.5511151231257827021e-17 0.49500000000000005107" rpy="-3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218755426e-19 5.0451325344937634402e-17 -0.049500000000000037026" rpy="0 0 0" />
      <mass value="0.084674561394042349716" />
      <inertia ixx="7.4921110353466270214e-05" ixy="0" ixz="0" iyy="7.4921110353466270214e-05" iyz="4.8018739292929050394e-21" izz="1.1526324669764020852e-05" />
    </inertial>
  </link>
  <link name="closedloop2_B">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop2_B_frame" type="fixed">
    <origin xyz="0 -5.5511151231257827021e-17 -0.099000000000000198952" rpy="-3.141592653589793116 -0 0" />
    <parent link="axis_1_4" />
    <child link="closedloop2_B" />
    <axis xyz="0 0 0" />
  </joint>
  <link name="axis_2_3">
    <visual>
      <origin xyz="0 -5.5511151231257827021e-17 0.59400100000000022327" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
      <material name="axis_2_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 -5.5511151231257827021e-17 0.59400100000000022327" rpy="3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218745797e-19 -4.2164182884571813914e-17 -0.049499499999999918565" rpy="0 0 0" />
      <mass value="0.084673706095442294317" />
      <inertia ixx="7.4918956465479033123e-05" ixy="0" ixz="0" iyy="7.4918956465479033123e-05" iyz="-4.9731802394140298642e-21" izz="1.1526208242242088692e-05" />
    </inertial>
  </link>
  <link name="closedloop1_B">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop1_B_frame" type="fixed">
    <origin xyz="0 -5.5511151231257827021e-17 -0.098999000000000059174" rpy="3.141592653589793116 -0 0" />
    <parent link="axis_2_3" />
    <child link="closedloop1_B" />
    <axis xyz="0 0 0" />
  </joint>
  <link name="axis_1_5">
    <visual>
      <origin xyz="0 0 0.49500000000000005107" rpy="-3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
      <material name="axis_1_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0.49500000000000005107" rpy="-3.141592653589793116 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218755426e-19 -5.0598258863201879973e-18 -0.049500000000000037026" rpy="0 0 0" />
      <mass value="0.084674561394042349716" />
      <inertia ixx="7.4921110353466270214e-05" ixy="0" ixz="0" iyy="7.4921110353466270214e-05" iyz="4.8018739292929050394e-21" izz="1.1526324669764020852e-05" />
    </inertial>
  </link>
  <link name="closedloop3_B">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop3_B_frame" type="fixed">
    <origin xyz="0 -5.5511151231257827021e-17 -0.099000000000000198952" rpy="-3.141592653589793116 -0 0" />
    <parent link="axis_1_5" />
    <child link="closedloop3_B" />
    <axis xyz="0 0 0" />
  </joint>
  <link name="axis_2_4">
    <visual>
      <origin xyz="0 2.7755575615628913511e-17 -0.6930000000000000604" rpy="-6.2948235302926546307e-17 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
      <material name="axis_2_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 2.7755575615628913511e-17 -0.6930000000000000604" rpy="-6.2948235302926546307e-17 -0 0" />
      <geometry>
        <mesh filename="package:///axis_2.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218745797e-19 2.3980141906264615499e-17 -0.049499499999999918565" rpy="0 0 0" />
      <mass value="0.084673706095442294317" />
      <inertia ixx="7.4918956465479033123e-05" ixy="0" ixz="0" iyy="7.4918956465479033123e-05" iyz="-4.8017374799637996147e-21" izz="1.1526208242242088692e-05" />
    </inertial>
  </link>
  <link name="closedloop4_B">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop4_B_frame" type="fixed">
    <origin xyz="0 2.7755575615628913511e-17 -0.098999000000000059174" rpy="3.141592653589793116 -0 0" />
    <parent link="axis_2_4" />
    <child link="closedloop4_B" />
    <axis xyz="0 0 0" />
  </joint>
  <link name="axis_1_6">
    <visual>
      <origin xyz="0 0 -0.59400000000000008349" rpy="6.2948235302926546307e-17 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
      <material name="axis_1_material">
        <color rgba="0.64705882352941179736 0.64705882352941179736 0.64705882352941179736 1.0" />
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.59400000000000008349" rpy="6.2948235302926546307e-17 -0 0" />
      <geometry>
        <mesh filename="package:///axis_1.stl" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="1.7356879633218755426e-19 5.0598258863201879973e-18 -0.049499999999999988454" rpy="0 0 0" />
      <mass value="0.084674561394042349716" />
      <inertia ixx="7.4921110353466270214e-05" ixy="0" ixz="0" iyy="7.4921110353466270214e-05" iyz="4.8018739292929050394e-21" izz="1.1526324669764020852e-05" />
    </inertial>
  </link>
  <link name="closedloop5_B">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1e-9" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="closedloop5_B_frame" type="fixed">
    <origin xyz="0 -5.5511151231257827021e-17 -0.099000000000000143441" rpy="-3.141592653589793116 -0 0" />
    <parent link="axis_1_6" />
    <child link="closedloop5_B" />
    <axis xyz="0 0 0" />
  </joint>
  <joint name="motor_6" type="prismatic">
    <origin xyz="0 0 -0.35820000000000012941" rpy="0 -0 0" />
    <parent link="motor_part_6" />
    <child link="part_4" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
    <joint_properties friction="0.0" />
  </joint>
  <link name="hip_part_int1_1">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="hip_part_int2_1">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="hip_part_motor_part_rev0" type="revolute">
    <origin xyz="-0.27500000000000007772 -0.22647302994931878262 -0.066000000000000003109" />
    <parent link="hip_part" />
    <child link="hip_part_int1_1" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_rev1" type="revolute">
    <parent link="hip_part_int1_1" />
    <child link="hip_part_int2_1" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_rev2" type="revolute">
    <parent link="hip_part_int2_1" />
    <child link="motor_part" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="hip_part_int1_2">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="hip_part_int2_2">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="hip_part_motor_part_2_rev0" type="revolute">
    <origin xyz="-0.09899999999999996303 -0.53131397208144126587 -0.066000000000000003109" />
    <parent link="hip_part" />
    <child link="hip_part_int1_2" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_2_rev1" type="revolute">
    <parent link="hip_part_int1_2" />
    <child link="hip_part_int2_2" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_2_rev2" type="revolute">
    <parent link="hip_part_int2_2" />
    <child link="motor_part_2" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="hip_part_int1_3">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="hip_part_int2_3">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="hip_part_motor_part_3_rev0" type="revolute">
    <origin xyz="0.099000000000000074052 -0.53131397208144148792 -0.066000000000000003109" />
    <parent link="hip_part" />
    <child link="hip_part_int1_3" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_3_rev1" type="revolute">
    <parent link="hip_part_int1_3" />
    <child link="hip_part_int2_3" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_3_rev2" type="revolute">
    <parent link="hip_part_int2_3" />
    <child link="motor_part_3" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="hip_part_int1_4">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="hip_part_int2_4">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="hip_part_motor_part_4_rev0" type="revolute">
    <origin xyz="0.2750000000000000222 -0.22647302994931894915 -0.066000000000000003109" />
    <parent link="hip_part" />
    <child link="hip_part_int1_4" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_4_rev1" type="revolute">
    <parent link="hip_part_int1_4" />
    <child link="hip_part_int2_4" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_4_rev2" type="revolute">
    <parent link="hip_part_int2_4" />
    <child link="motor_part_4" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="hip_part_int1_5">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="hip_part_int2_5">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="hip_part_motor_part_5_rev0" type="revolute">
    <origin xyz="-0.1760000000000000453 -0.054999999999999993339 -0.066000000000000003109" />
    <parent link="hip_part" />
    <child link="hip_part_int1_5" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_5_rev1" type="revolute">
    <parent link="hip_part_int1_5" />
    <child link="hip_part_int2_5" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_5_rev2" type="revolute">
    <parent link="hip_part_int2_5" />
    <child link="motor_part_5" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="foot_part_int1_6">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="foot_part_int2_6">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="foot_part_axis_1_4_rev0" type="revolute">
    <origin xyz="-0.090749999999999997335 -0.15718361078687548282 -1.1102230246251565404e-16" />
    <parent link="foot_part" />
    <child link="foot_part_int1_6" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_1_4_rev1" type="revolute">
    <parent link="foot_part_int1_6" />
    <child link="foot_part_int2_6" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_1_4_rev2" type="revolute">
    <parent link="foot_part_int2_6" />
    <child link="axis_1_4" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="foot_part_int1_7">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="foot_part_int2_7">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="foot_part_axis_2_3_rev0" type="revolute">
    <origin xyz="-0.090749999999999997335 -0.15718361078687553833 0" />
    <parent link="foot_part" />
    <child link="foot_part_int1_7" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_2_3_rev1" type="revolute">
    <parent link="foot_part_int1_7" />
    <child link="foot_part_int2_7" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_2_3_rev2" type="revolute">
    <parent link="foot_part_int2_7" />
    <child link="axis_2_3" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="foot_part_int1_8">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="foot_part_int2_8">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="foot_part_axis_1_5_rev0" type="revolute">
    <origin xyz="0.090750000000000025091 -0.15718361078687545507 -1.1102230246251565404e-16" />
    <parent link="foot_part" />
    <child link="foot_part_int1_8" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_1_5_rev1" type="revolute">
    <parent link="foot_part_int1_8" />
    <child link="foot_part_int2_8" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_1_5_rev2" type="revolute">
    <parent link="foot_part_int2_8" />
    <child link="axis_1_5" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="foot_part_int1_9">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="foot_part_int2_9">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="foot_part_axis_2_4_rev0" type="revolute">
    <origin xyz="0.090750000000000025091 -0.15718361078687545507 0" />
    <parent link="foot_part" />
    <child link="foot_part_int1_9" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_2_4_rev1" type="revolute">
    <parent link="foot_part_int1_9" />
    <child link="foot_part_int2_9" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_2_4_rev2" type="revolute">
    <parent link="foot_part_int2_9" />
    <child link="axis_2_4" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="foot_part_int1_10">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="foot_part_int2_10">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="foot_part_axis_1_6_rev0" type="revolute">
    <origin xyz="0 0 0" />
    <parent link="foot_part" />
    <child link="foot_part_int1_10" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_1_6_rev1" type="revolute">
    <parent link="foot_part_int1_10" />
    <child link="foot_part_int2_10" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="foot_part_axis_1_6_rev2" type="revolute">
    <parent link="foot_part_int2_10" />
    <child link="axis_1_6" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="part_4_int1_11">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="part_4_int2_11">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="part_4_foot_part_rev0" type="revolute">
    <origin xyz="0 0 -0.19800000000000006484" />
    <parent link="part_4" />
    <child link="part_4_int1_11" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="part_4_foot_part_rev1" type="revolute">
    <parent link="part_4_int1_11" />
    <child link="part_4_int2_11" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="part_4_foot_part_rev2" type="revolute">
    <parent link="part_4_int2_11" />
    <child link="foot_part" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
  <link name="hip_part_int1_12">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <link name="hip_part_int2_12">
    <inertial>
      <mass value="0.0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="hip_part_motor_part_6_rev0" type="revolute">
    <origin xyz="0.17600000000000012856 -0.054999999999999993339 -0.066000000000000003109" />
    <parent link="hip_part" />
    <child link="hip_part_int1_12" />
    <axis xyz="1 0 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_6_rev1" type="revolute">
    <parent link="hip_part_int1_12" />
    <child link="hip_part_int2_12" />
    <axis xyz="0 1 0" />
    <limit effort="1" velocity="20" />
  </joint>
  <joint name="hip_part_motor_part_6_rev2" type="revolute">
    <parent link="hip_part_int2_12" />
    <child link="motor_part_6" />
    <axis xyz="0 0 1" />
    <limit effort="1" velocity="20" />
  </joint>
</robot>

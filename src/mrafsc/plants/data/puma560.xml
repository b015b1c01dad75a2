<?xml version="1.0"?>
<!--
  PUMA 560, all six joints, generated from roboticstoolbox.models.DH.Puma560() with the numbers
  of puma560.urdf (same generator; sources and DH table there). Units SI, angles in radians.
  Torque limits: joint actuatorfrcrange and the <motor> control ranges (N m).
  Corrected for MuJoCo (a physical rigid body; the URDF keeps the data as given):
  link1: principal moments 0 0.35 0 kg m^2 (data) written as 0.175 0.35 0.175
  link1: mass 0 kg (data) written as 0.001 kg
  link3: principal moments 0.066 0.086 0.0125 kg m^2 (data) written as 0.06975 0.086 0.01625
  Capsules are visual only (no mass: inertiafromgeom=false; no contacts).
  Generated on 2026-12-16 by: python -m mrafsc.plants._make_puma560_urdf
  Do not edit by hand.
-->
<mujoco model="puma560">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="RK4"/>
  <default>
    <geom contype="0" conaffinity="0" size="0.04" rgba="0.7 0.7 0.75 1"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0" quat="1.0 0 0 0">
      <joint name="joint1" axis="0 0 1" range="-2.792526803190927 2.792526803190927" actuatorfrcrange="-97.6 97.6"/>
      <inertial pos="0 0 0.6718299999999999" quat="0.7071067811865476 0.7071067811865476 0 0" mass="0.001" diaginertia="0.175 0.35 0.175"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.6718299999999999"/>
      <body name="link2" pos="0 0 0.6718299999999999" quat="0.7071067811865476 0.7071067811865476 0 0">
        <joint name="joint2" axis="0 0 1" range="-0.7853981633974483 3.9269908169872414" actuatorfrcrange="-186.4 186.4"/>
        <inertial pos="0.068 0.006 0.2275" quat="1.0 0 0 0" mass="17.4" diaginertia="0.13 0.524 0.539"/>
        <geom type="capsule" fromto="0 0 0 0.4318 0 0"/>
        <body name="link3" pos="0.4318 0 0" quat="1.0 0 0 0">
          <joint name="joint3" axis="0 0 1" range="-3.9269908169872414 0.7853981633974483" actuatorfrcrange="-89.4 89.4"/>
          <inertial pos="0 0.07 0.16415" quat="0.7071067811865476 -0.7071067811865476 0 0" mass="4.8" diaginertia="0.06975 0.086 0.01625"/>
          <geom type="capsule" fromto="0 0 0 0.0203 0 0.15005"/>
          <body name="link4" pos="0.0203 0 0.15005" quat="0.7071067811865476 -0.7071067811865476 0 0">
            <joint name="joint4" axis="0 0 1" range="-1.9198621771937625 2.9670597283903604" actuatorfrcrange="-24.2 24.2"/>
            <inertial pos="0 0 0.45080000000000003" quat="0.7071067811865476 0.7071067811865476 0 0" mass="0.82" diaginertia="0.0018 0.0013 0.0018"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.4318"/>
            <body name="link5" pos="0 0 0.4318" quat="0.7071067811865476 0.7071067811865476 0 0">
              <joint name="joint5" axis="0 0 1" range="-1.7453292519943295 1.7453292519943295" actuatorfrcrange="-20.1 20.1"/>
              <inertial pos="0 0 0" quat="0.7071067811865476 -0.7071067811865476 0 0" mass="0.34" diaginertia="0.0003 0.0004 0.0003"/>
              <body name="link6" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865476 0 0">
                <joint name="joint6" axis="0 0 1" range="-4.642575810304916 4.642575810304916" actuatorfrcrange="-21.3 21.3"/>
                <inertial pos="0 0 0.032" quat="1.0 0 0 0" mass="0.09" diaginertia="0.00015 0.00015 4e-05"/>
                <site name="wrist_center" pos="0 0 0" quat="1.0 0 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="joint1" joint="joint1" ctrlrange="-97.6 97.6"/>
    <motor name="joint2" joint="joint2" ctrlrange="-186.4 186.4"/>
    <motor name="joint3" joint="joint3" ctrlrange="-89.4 89.4"/>
    <motor name="joint4" joint="joint4" ctrlrange="-24.2 24.2"/>
    <motor name="joint5" joint="joint5" ctrlrange="-20.1 20.1"/>
    <motor name="joint6" joint="joint6" ctrlrange="-21.3 21.3"/>
  </actuator>
</mujoco>

"""The simulated Panda: MuJoCo scene, joint friction with stiction, momentum observer, reflexes."""

"""The operator's side: the hand (an arm impedance through a compliant grip), the virtual worlds
that give F_des, and the tasks that draw each episode. Pure numpy; beside ``delta_gym.device``."""
